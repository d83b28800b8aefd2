//! The `softpid` binary: parses the command line and maps library errors to exit codes
//! (0 success, 2 bad input, 1 internal failure). All work is done in [`softpid::cli`].

fn main() {
    std::process::exit(softpid::cli::main_with_args(std::env::args_os()));
}
