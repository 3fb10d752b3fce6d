//! The `drillsim` command-line tool: a thin front end on the `drillsim` library.

mod cli;
mod output;
mod scenarios;
mod serve;

fn main() {
    // Output piped into `head` and closed early ends the program quietly, as for any Unix tool.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    // SIGINT and SIGTERM remove unfinished output before the program ends (output::atomic).
    if let Err(e) = output::atomic::install_signal_cleanup() {
        eprintln!("warning: cannot install the signal handler: {e}");
    }
    if let Err(e) = cli::main() {
        eprintln!("error: {}", cli::shorten(&format!("{e:#}")));
        std::process::exit(1);
    }
}
