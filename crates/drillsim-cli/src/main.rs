//! The `drillsim` command-line tool: a thin front end on the `drillsim` library.

mod cli;
mod output;

fn main() {
    // Output piped into `head` and closed early ends the program quietly, as for any Unix tool.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    if let Err(e) = cli::main() {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
