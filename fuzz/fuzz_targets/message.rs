//! Messages, structure-aware: a header whose version and size are mostly right (so
//! the checks past them are reached), with arbitrary fields after it.
#![no_main]

use arbitrary::Arbitrary;
use marta_app::running::inputs::Input;
use marta_runtime::messages::MESSAGE_VERSION;

#[derive(Debug, Arbitrary)]
struct Header {
    right_version: bool,
    version: u32,
    right_size: bool,
    size: u32,
    episode: u32,
    step: u32,
    phase: u32,
}

#[derive(Debug, Arbitrary)]
struct Message {
    kind: u8,
    header: Header,
    body: Vec<u8>,
}

/// The sizes of the six message types, in the order `Input::Message` numbers them.
fn size_of(kind: u8) -> u32 {
    use marta_runtime::messages::*;
    (match kind % 6 {
        0 => std::mem::size_of::<Frame>(),
        1 => std::mem::size_of::<Salience>(),
        2 => std::mem::size_of::<Command>(),
        3 => std::mem::size_of::<StepLog>(),
        4 => std::mem::size_of::<Body>(),
        _ => std::mem::size_of::<AttentionControl>(),
    }) as u32
}

libfuzzer_sys::fuzz_target!(|m: Message| {
    let h = &m.header;
    let version = if h.right_version { MESSAGE_VERSION } else { h.version };
    let size = if h.right_size { size_of(m.kind) } else { h.size };
    let mut bytes = vec![m.kind];
    for v in [version, size, h.episode, h.step, h.phase % 3, 0] {
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    bytes.extend_from_slice(&m.body);
    Input::Message.feed(&bytes);
});
