//! The `infimix` command-line tool: a thin shell over the library crates.
//! `main` parses the arguments; each command (one module under `commands/`)
//! turns its flags into the library's configuration and calls the library
//! (`infimix`), the file readers and writers (`infimix-io`) or the
//! experiments (`infimix-experiments`).

mod commands;
mod progress;

use clap::{Parser, Subcommand};

/// infimix: Dirichlet-process mixtures of Gaussians and infinite-mixture policy
/// search, which finds every good solution of a task instead of one.
#[derive(Debug, Parser)]
#[command(name = "infimix", version)]
struct Cli {
    /// Hide progress bars (they are also hidden when stderr is not a terminal).
    #[arg(long, short, global = true)]
    quiet: bool,

    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    // Each command's help text lives with its arguments.
    Cluster(commands::cluster::Args),
    /// Benchmarks that write figures (the CEC 2013 niching benchmark).
    #[command(subcommand)]
    Bench(commands::bench::Bench),
    Demo(infimix_experiments::demo::Args),
    Eval(commands::eval::Args),
    Solve(commands::solve::Args),
    Init(commands::asktell::InitArgs),
    Ask(commands::asktell::AskArgs),
    Tell(commands::asktell::TellArgs),
    Status(commands::asktell::StatusArgs),
    /// Run one of the experiments that reproduce the thesis.
    #[command(subcommand)]
    Experiment(commands::experiment::Experiment),
}

fn main() -> std::process::ExitCode {
    restore_sigpipe();
    let cli = Cli::parse();
    let ctx = commands::Context { quiet: cli.quiet };
    let bars = progress::Bars { quiet: cli.quiet };
    let result = match cli.command {
        Command::Cluster(args) => commands::cluster::run(&ctx, args),
        Command::Bench(b) => commands::bench::run(&ctx, b),
        Command::Demo(args) => infimix_experiments::demo::run(&args, &bars),
        Command::Eval(args) => commands::eval::run(&ctx, args),
        Command::Solve(args) => commands::solve::run(&ctx, args),
        Command::Init(args) => commands::asktell::run_init(&ctx, args),
        Command::Ask(args) => commands::asktell::run_ask(&ctx, args),
        Command::Tell(args) => commands::asktell::run_tell(&ctx, args),
        Command::Status(args) => commands::asktell::run_status(&ctx, args),
        Command::Experiment(exp) => commands::experiment::run(&ctx, exp),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// Rust ignores SIGPIPE, so `infimix ... | head` would panic on the first write
/// after `head` exits; restore the default so the process ends quietly, as Unix
/// tools do.
fn restore_sigpipe() {
    #[cfg(unix)]
    // SAFETY: called once at the start of main, before any thread exists;
    // SIG_DFL is a valid disposition for SIGPIPE.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}
