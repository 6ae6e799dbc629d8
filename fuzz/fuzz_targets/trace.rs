//! Latency trace files (`perception.latency.model = "trace"`): either a trace of latencies
//! >= 1 us, at least one, or an error naming a line that exists.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use perception::latency::{LatencyTrace, TraceError, TraceOrder};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    match LatencyTrace::parse_file(Path::new("fuzz.csv"), text, TraceOrder::Sequence) {
        Ok(t) => assert!(!t.latencies_us().is_empty() && t.latencies_us().iter().all(|&l| l >= 1)),
        Err(TraceError::Line { line, .. }) => {
            assert!(line >= 1 && line <= text.lines().count(), "line {line}")
        }
        Err(TraceError::Empty { .. }) => {}
        Err(e) => panic!("parsing text cannot fail to read: {e}"),
    }
});
