fn main() -> std::process::ExitCode {
    sinter::cli::main()
}
