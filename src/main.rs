//! The `c2f` binary: parse the command line, run it, map errors to a message and exit code.

fn main() -> std::process::ExitCode {
    c2f::cli::main()
}
