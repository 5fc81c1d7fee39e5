//! Printing that never stops a run: `colloc run ... | head -1` closes stdout
//! early, and with SIGPIPE ignored (see `main`) `println!` would panic on
//! the failed write. These macros write to stdout or stderr and drop any
//! write error: the run, its outputs and its exit code do not depend on
//! whether anyone still reads.

/// `println!` to stdout, ignoring write errors (a closed pipe).
#[macro_export]
macro_rules! outln {
    () => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout());
    }};
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($arg)*);
    }};
}

/// `print!` to stdout, ignoring write errors.
#[macro_export]
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stdout(), $($arg)*);
    }};
}

/// `eprintln!` to stderr, ignoring write errors.
#[macro_export]
macro_rules! errln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}
