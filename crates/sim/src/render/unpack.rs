//! Splitting the colour target's rgba8 pixels into the frame's rgb bytes and object
//! ids (the alpha byte). Every frame passes through here, and at 256² it was a sixth
//! of a frame's instructions, so x86-64 machines with SSSE3 shuffle sixteen pixels at
//! a time; the portable loop does the rest, and the two give the same bytes.

/// Splits rgba8 pixels into rgb bytes and ids (alpha).
pub(super) fn unpack_color(src: &[u8], rgb: &mut [u8], ids: &mut [u16]) {
    #[cfg(target_arch = "x86_64")]
    let done = ssse3::unpack_color(src, rgb, ids);
    #[cfg(not(target_arch = "x86_64"))]
    let done = 0;
    portable(&src[4 * done..], &mut rgb[3 * done..], &mut ids[done..]);
}

/// Four pixels at a time as words: three u32 stores of rgb instead of twelve byte
/// stores.
pub(super) fn portable(src: &[u8], rgb: &mut [u8], ids: &mut [u16]) {
    let mut s = src.chunks_exact(16);
    let mut d = rgb.chunks_exact_mut(12);
    let mut i = ids.chunks_exact_mut(4);
    for ((s4, d4), i4) in (&mut s).zip(&mut d).zip(&mut i) {
        let p =
            |k: usize| u32::from_le_bytes([s4[4 * k], s4[4 * k + 1], s4[4 * k + 2], s4[4 * k + 3]]);
        let (p0, p1, p2, p3) = (p(0), p(1), p(2), p(3));
        let words = [
            (p0 & 0x00ff_ffff) | (p1 << 24),
            ((p1 >> 8) & 0xffff) | (p2 << 16),
            ((p2 >> 16) & 0xff) | (p3 << 8),
        ];
        for (dst, w) in d4.chunks_exact_mut(4).zip(words) {
            dst.copy_from_slice(&w.to_le_bytes());
        }
        for (id, px) in i4.iter_mut().zip([p0, p1, p2, p3]) {
            *id = (px >> 24) as u16;
        }
    }
    let (s, d, i) = (s.remainder(), d.into_remainder(), i.into_remainder());
    for ((px, dst), id) in s
        .chunks_exact(4)
        .zip(d.chunks_exact_mut(3))
        .zip(i.iter_mut())
    {
        dst.copy_from_slice(&px[..3]);
        *id = u16::from(px[3]);
    }
}

#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
pub(super) mod ssse3 {
    use std::arch::x86_64::{
        __m128i, _mm_loadu_si128, _mm_or_si128, _mm_setzero_si128, _mm_shuffle_epi8,
        _mm_slli_si128, _mm_srli_si128, _mm_storeu_si128, _mm_unpackhi_epi8, _mm_unpacklo_epi8,
    };

    /// The pshufb mask that packs four pixels' rgb into the low twelve bytes (index
    /// -1, high bit set, writes zero).
    const RGB: [i8; 16] = [0, 1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 14, -1, -1, -1, -1];

    /// The masks that put the alpha bytes of the k-th four pixels at bytes 4k..4k+4.
    const ALPHA: [[i8; 16]; 4] = {
        let mut m = [[-1i8; 16]; 4];
        let mut k = 0;
        while k < 4 {
            let mut j = 0;
            while j < 4 {
                m[k][4 * k + j] = 4 * j as i8 + 3;
                j += 1;
            }
            k += 1;
        }
        m
    };

    /// Unpacks the whole groups of sixteen pixels and returns how many pixels that
    /// was: none where the processor lacks SSSE3.
    pub fn unpack_color(src: &[u8], rgb: &mut [u8], ids: &mut [u16]) -> usize {
        if !std::arch::is_x86_feature_detected!("ssse3") {
            return 0;
        }
        let groups = src
            .as_chunks::<64>()
            .0
            .iter()
            .zip(rgb.as_chunks_mut::<48>().0)
            .zip(ids.as_chunks_mut::<16>().0);
        let mut done = 0;
        for ((s, d), i) in groups {
            // SAFETY: SSSE3 was detected above.
            unsafe { sixteen(s, d, i) };
            done += 16;
        }
        done
    }

    /// Sixteen pixels: four loads, rgb gathered by byte shuffles into three stores,
    /// alpha gathered into one vector and widened to u16.
    #[target_feature(enable = "ssse3")]
    fn sixteen(s: &[u8; 64], d: &mut [u8; 48], ids: &mut [u16; 16]) {
        let load = |p: *const i8| -> __m128i {
            // SAFETY: every pointer passed here starts 16 readable bytes.
            unsafe { _mm_loadu_si128(p.cast()) }
        };
        let px: [__m128i; 4] = std::array::from_fn(|k| load(s[16 * k..].as_ptr().cast()));
        let rgb = load(RGB.as_ptr());
        let r = px.map(|p| _mm_shuffle_epi8(p, rgb));
        let out = [
            _mm_or_si128(r[0], _mm_slli_si128::<12>(r[1])),
            _mm_or_si128(_mm_srli_si128::<4>(r[1]), _mm_slli_si128::<8>(r[2])),
            _mm_or_si128(_mm_srli_si128::<8>(r[2]), _mm_slli_si128::<4>(r[3])),
        ];
        let a = (0..4).fold(_mm_setzero_si128(), |acc, k| {
            _mm_or_si128(acc, _mm_shuffle_epi8(px[k], load(ALPHA[k].as_ptr())))
        });
        let zero = _mm_setzero_si128();
        // SAFETY: three 16-byte stores fill the 48 bytes of `d`, two fill the 32
        // bytes of `ids`.
        unsafe {
            for (k, o) in out.into_iter().enumerate() {
                _mm_storeu_si128(d[16 * k..].as_mut_ptr().cast(), o);
            }
            _mm_storeu_si128(ids.as_mut_ptr().cast(), _mm_unpacklo_epi8(a, zero));
            _mm_storeu_si128(ids[8..].as_mut_ptr().cast(), _mm_unpackhi_epi8(a, zero));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{portable, unpack_color};

    /// Rgb and ids split pixel by pixel, the definition both paths must meet.
    fn by_pixel(src: &[u8]) -> (Vec<u8>, Vec<u16>) {
        let rgb = src
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect();
        let ids = src.chunks_exact(4).map(|p| u16::from(p[3])).collect();
        (rgb, ids)
    }

    fn check(f: fn(&[u8], &mut [u8], &mut [u16])) {
        for w in [1usize, 3, 4, 5, 15, 16, 17, 31, 32, 33, 64, 67, 256, 4096] {
            let src: Vec<u8> = (0..4 * w).map(|k| (k * 37 + 11) as u8).collect();
            let (mut rgb, mut ids) = (vec![0u8; 3 * w], vec![0u16; w]);
            f(&src, &mut rgb, &mut ids);
            assert_eq!((rgb, ids), by_pixel(&src), "width {w}");
        }
    }

    #[test]
    fn the_portable_unpacking_equals_pixel_by_pixel_unpacking_at_every_width() {
        check(portable);
    }

    #[test]
    fn the_dispatched_unpacking_equals_pixel_by_pixel_unpacking_at_every_width() {
        check(unpack_color);
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_ssse3_unpacking_covers_whole_groups_of_sixteen() {
        if !std::arch::is_x86_feature_detected!("ssse3") {
            return;
        }
        let src: Vec<u8> = (0..4 * 40).map(|k| (k * 53 + 7) as u8).collect();
        let (mut rgb, mut ids) = (vec![0u8; 120], vec![0u16; 40]);
        assert_eq!(super::ssse3::unpack_color(&src, &mut rgb, &mut ids), 32);
        let (want_rgb, want_ids) = by_pixel(&src[..128]);
        assert_eq!((&rgb[..96], &ids[..32]), (&want_rgb[..], &want_ids[..]));
        assert!(rgb[96..].iter().all(|&b| b == 0) && ids[32..].iter().all(|&i| i == 0));
    }
}
