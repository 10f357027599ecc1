use clap::Parser;

fn main() -> std::process::ExitCode {
    let args = wtln::cli::Cli::parse();
    match wtln::cli::run(args) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
