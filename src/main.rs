fn main() -> std::process::ExitCode {
    symtrack::cli::main()
}
