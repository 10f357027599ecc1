use clap::Parser;

fn main() -> std::process::ExitCode {
    #[cfg(all(unix, feature = "learned"))]
    passive_openmp_workers();
    let args = wtln::cli::Cli::parse();
    match wtln::cli::run(args) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// libtorch's OpenMP workers busy-wait between operations by default,
/// which starves the rayon workers that step episodes on the same cores
/// (one PPO iteration took 68 s instead of 11 s next to another busy
/// process). libgomp reads its wait policy once, when it is loaded, before
/// `main`; so unless the user chose a policy, the program restarts itself
/// once with `OMP_WAIT_POLICY=PASSIVE`. Results do not depend on it.
#[cfg(all(unix, feature = "learned"))]
fn passive_openmp_workers() {
    use std::os::unix::process::CommandExt;
    const POLICY: &str = "OMP_WAIT_POLICY";
    if std::env::var_os(POLICY).is_some() {
        return;
    }
    let Ok(exe) = std::env::current_exe() else {
        return;
    };
    let mut args = std::env::args_os();
    let mut command = std::process::Command::new(exe);
    if let Some(arg0) = args.next() {
        command.arg0(arg0);
    }
    // `exec` returns only if the restart failed; then run on as we are.
    let error = command.args(args).env(POLICY, "PASSIVE").exec();
    eprintln!(
        "note: could not restart with {POLICY}=PASSIVE ({error}); libtorch's threads may spin"
    );
}
