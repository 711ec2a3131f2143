//! The lengths an MCAP record claims, checked against the record before the `mcap`
//! crate parses it. That crate (0.26, through binrw) reserves the length a string or
//! a byte field claims before it reads it, so a damaged 32-bit length asked for up to
//! 4 GiB; here every such length must fit in what is left of its record.

/// One field of a record's layout.
#[derive(Clone, Copy)]
enum Field {
    /// So many fixed bytes.
    Fixed(usize),
    /// A u32 length, then that many bytes (a string, or a schema's data).
    Sized,
    /// A u32 byte length, then strings in pairs (a string map).
    StringMap,
    /// A u32 byte length, then fixed-size entries (read entry by entry: no reserve).
    FixedMap,
    /// A u64 length, then that many bytes (an attachment's data, a chunk's records).
    Long,
    /// The rest of the record.
    Rest,
}

use Field::{Fixed, FixedMap, Long, Rest, Sized, StringMap};

/// The layout of each record the reader parses that holds lengths, by opcode.
fn layout(opcode: u8) -> Option<&'static [Field]> {
    Some(match opcode {
        // Header: profile, library.
        0x01 => &[Sized, Sized],
        // Schema: id, name, encoding, data.
        0x03 => &[Fixed(2), Sized, Sized, Sized],
        // Channel: id, schema id, topic, message encoding, metadata.
        0x04 => &[Fixed(4), Sized, Sized, StringMap],
        // Message: channel, sequence, log and publish time, data.
        0x05 => &[Fixed(22), Rest],
        // Chunk: start and end time, uncompressed size and CRC, compression, records.
        0x06 => &[Fixed(28), Sized, Long],
        // Message index: channel, then (time, offset) entries.
        0x07 => &[Fixed(2), FixedMap],
        // Chunk index: times, offset, length, index offsets, index length,
        // compression, sizes.
        0x08 => &[Fixed(32), FixedMap, Fixed(8), Sized, Fixed(16)],
        // Attachment: log and create time, name, media type, data, CRC.
        0x09 => &[Fixed(16), Sized, Sized, Long, Fixed(4)],
        // Attachment index: offset, length, times, data size, name, media type.
        0x0A => &[Fixed(40), Sized, Sized],
        // Statistics: counts and times, then per-channel counts.
        0x0B => &[Fixed(42), FixedMap],
        // Metadata: name, map.
        0x0C => &[Sized, StringMap],
        // Metadata index: offset, length, name.
        0x0D => &[Fixed(16), Sized],
        _ => return None,
    })
}

/// Whether every length in record `body` (of `opcode`) fits in the record.
pub fn fits(opcode: u8, body: &[u8]) -> bool {
    let Some(fields) = layout(opcode) else {
        return true;
    };
    let mut at = 0usize;
    for f in fields {
        let next = match f {
            Fixed(n) => at.checked_add(*n),
            Sized | StringMap | FixedMap => u32_span(body, at),
            Long => u64_span(body, at),
            Rest => Some(body.len()),
        };
        match next {
            Some(end) if end <= body.len() => {
                if matches!(f, StringMap) && !strings_fit(&body[at + 4..end]) {
                    return false;
                }
                at = end;
            }
            _ => return false,
        }
    }
    true
}

/// The one record `slice` should hold (opcode, u64 length, body) fits in it.
pub fn record_fits(slice: &[u8]) -> bool {
    let body = slice
        .get(1..9)
        .and_then(|b| usize::try_from(u64::from_le_bytes(b.try_into().ok()?)).ok())
        .and_then(|len| slice.get(9..len.checked_add(9)?));
    body.is_some_and(|b| fits(slice[0], b))
}

/// Every top-level record of an MCAP file (after its magic) has lengths that fit.
pub fn file_fits(bytes: &[u8], magic: usize) -> bool {
    let mut at = magic;
    let end = bytes.len().saturating_sub(magic);
    while at < end {
        let Some(len) = bytes
            .get(at + 1..at + 9)
            .and_then(|b| usize::try_from(u64::from_le_bytes(b.try_into().ok()?)).ok())
        else {
            return false;
        };
        let Some(body) = (at + 9).checked_add(len).and_then(|e| bytes.get(at + 9..e)) else {
            return false;
        };
        if !fits(bytes[at], body) {
            return false;
        }
        at += 9 + len;
    }
    true
}

/// The end of a u32-length field at `at`.
fn u32_span(body: &[u8], at: usize) -> Option<usize> {
    let n = u32::from_le_bytes(body.get(at..at.checked_add(4)?)?.try_into().ok()?);
    (at + 4).checked_add(usize::try_from(n).ok()?)
}

/// The end of a u64-length field at `at`.
fn u64_span(body: &[u8], at: usize) -> Option<usize> {
    let n = u64::from_le_bytes(body.get(at..at.checked_add(8)?)?.try_into().ok()?);
    (at + 8).checked_add(usize::try_from(n).ok()?)
}

/// Strings one after another fill `map` exactly.
fn strings_fit(map: &[u8]) -> bool {
    let mut at = 0;
    while at < map.len() {
        match u32_span(map, at) {
            Some(end) if end <= map.len() => at = end,
            _ => return false,
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sized(s: &[u8]) -> Vec<u8> {
        [&(s.len() as u32).to_le_bytes()[..], s].concat()
    }

    #[test]
    fn a_metadata_record_fits_and_a_claimed_length_past_it_does_not() {
        let map = [sized(b"k"), sized(b"v")].concat();
        let good = [sized(b"marta"), sized(&map)].concat();
        assert!(fits(0x0C, &good));
        let mut bad = good.clone();
        bad[..4].copy_from_slice(&0x8800_0000u32.to_le_bytes());
        assert!(!fits(0x0C, &bad));
        let mut bad_value = good.clone();
        let v = good.len() - 5;
        bad_value[v..v + 4].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(!fits(0x0C, &bad_value));
        // Records without lengths, and unknown ones, are left to the parser.
        assert!(fits(0x0F, &[0; 4]) && fits(0x80, &[1, 2, 3]));
    }

    #[test]
    fn a_file_whose_record_outruns_it_does_not_fit() {
        let magic = 8;
        let rec =
            |op: u8, body: &[u8]| [&[op][..], &(body.len() as u64).to_le_bytes(), body].concat();
        let header = rec(0x01, &[sized(b"p"), sized(b"l")].concat());
        let file = [&[0u8; 8][..], &header, &[0u8; 8]].concat();
        assert!(file_fits(&file, magic));
        let mut long = file.clone();
        long[9..17].copy_from_slice(&u64::MAX.to_le_bytes());
        assert!(!file_fits(&long, magic));
    }
}
