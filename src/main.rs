//! The `talus` command line. See `talus --help` and the README.

use talus_plugins as _; // link every shipped plugin into the registry

/// mimalloc keeps freed memory for reuse: the fields and list builds allocate large scratch
/// arrays at every evaluation, and fresh pages cost a fault each (notably on virtual
/// machines); measured 9 % off an fmm evaluation at 3000 grains (docs/benchmarks.md).
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> std::process::ExitCode {
    talus::cli::main()
}
