fn main() {
    std::process::exit(rootdem::cli::main());
}
