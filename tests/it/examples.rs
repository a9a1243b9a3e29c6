//! The library's examples (`examples/`). `cargo test` builds every example, so a change of the
//! public API that breaks one fails the tests; here `shader_check` also runs, under the tests'
//! validated device (which fails on any validation message, teardown included).

use crate::gpu_common::with_gpu;

// The example itself, not a copy: its `main` is not called here.
#[path = "../../examples/shader_check.rs"]
#[allow(dead_code)]
mod shader_check;

/// An external kernel compiled at run time, its buffers and specialisation constants bound by
/// name, gives its Rust twin's results.
#[test]
fn shader_check_runs_an_external_kernel_as_its_rust_twin() {
    let report = with_gpu(|gpu| shader_check::check(gpu).unwrap_or_else(|e| panic!("shader_check: {e}")));
    assert!(report.worst <= 1e-6, "worst difference {} at {}", report.worst, report.at);
}
