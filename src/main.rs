//! The `c2f` binary: parse the command line, run it, map errors to a message and exit code.

fn main() -> std::process::ExitCode {
    // A closed pipe (`c2f list | head -1`) ends the process quietly, as for any Unix tool, instead
    // of a panic on the next print (Rust ignores SIGPIPE by default).
    // SAFETY: restoring the default disposition of one signal before any thread starts.
    unsafe { libc::signal(libc::SIGPIPE, libc::SIG_DFL) };
    c2f::cli::main()
}
