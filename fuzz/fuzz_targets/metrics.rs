//! The metrics loader on raw bytes.
#![no_main]

use marta_app::running::inputs::Input;

libfuzzer_sys::fuzz_target!(|bytes: &[u8]| {
    Input::Metrics.feed(bytes);
});
