//! Arbitrary bytes, as UTF-8-lossy text, through the scene parser: it must return `Ok` or `Err`,
//! never panic (nor abort, overflow the stack or run out of memory).
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let _ = beamseg::scene::parse_scene(&text, Path::new("fuzz.toml"));
});
