//! The `tenon` binary: everything lives in `tenon::cli`.

fn main() -> std::process::ExitCode {
    tenon::cli::main()
}
