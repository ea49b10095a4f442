//! `terraind`: the terrain daemon's command line.
//!
//! Raw clap arguments are turned into a validated configuration, then into
//! `run(config)`; only this function turns errors into an exit code
//! (0 success, 1 runtime failure, 2 usage error from clap). Without a
//! subcommand it runs the daemon, or with `--replay` a replay (the library
//! `terrain_daemon` holds both). The experiments and reports are `terrain-lab`.

mod cli;
mod commands;
mod run;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    let result = match args.command {
        Some(cli::Command::Features(a)) => commands::features::FeaturesJob::from_args(a)
            .and_then(|job| commands::features::run(&job)),
        Some(cli::Command::Train(a)) => commands::train::TrainJob::from_args(a).and_then(|job| {
            let (model, outcome) = commands::train::run(&job)?;
            commands::train::print_summary(&model, &outcome, &job.out);
            Ok(())
        }),
        Some(cli::Command::Log(cli::LogCommand::Recover(a))) => commands::log::recover(&a),
        None => run::run(args.run),
    };
    terrain_cli::exit_code("terraind", result)
}
