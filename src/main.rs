//! The `symtrack` command line (see README): a thin layer over the library.

mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}
