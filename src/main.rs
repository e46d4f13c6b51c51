//! The `talus` command line. See `talus --help` and the README.

use talus_plugins as _; // link every shipped plugin into the registry

fn main() -> std::process::ExitCode {
    talus::cli::main()
}
