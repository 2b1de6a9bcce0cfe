//! `delta-server`: the control loop, the drivers and the HTTP/WebSocket API of delta-teleop.

mod api;
mod auth;
mod cli;
mod clients;
mod control_loop;
mod json_body;
mod kinematics_cli;
mod metrics;
mod realtime;
mod record;
mod replay;
mod report;
mod robot_source;
mod serve;
mod source;
mod streams;
mod tune;
mod web;
mod ws;

use clap::Parser;

use cli::{Cli, Command};

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        None => serve::run(cli.serve),
        Some(Command::Serve(args)) => serve::run(args),
        Some(Command::Info(robot)) => kinematics_cli::info(&robot),
        Some(Command::Ik(args)) => kinematics_cli::run(kinematics_cli::Direction::Inverse, &args),
        Some(Command::Fk(args)) => kinematics_cli::run(kinematics_cli::Direction::Forward, &args),
        Some(Command::Statics(args)) => {
            kinematics_cli::run(kinematics_cli::Direction::Statics, &args)
        }
        Some(Command::Report(args)) => report::run(&args.robot.robot, &args.out),
        Some(Command::Tune(args)) => tune::run(&args),
        Some(Command::Replay(args)) => serve::replay(args),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("delta-server: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
