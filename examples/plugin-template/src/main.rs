//! The talus command line with this crate's plugins: `talus run`, `talus analytic`,
//! `talus plugins`... all see `lade-duncan`, `effective-radius` and `linear-profile`.
use talus_plugin_template as _;
fn main() -> std::process::ExitCode {
    talus::cli::main()
}
