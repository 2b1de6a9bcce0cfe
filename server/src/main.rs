//! `delta-server`: parses the command line and runs what it names: the server itself (the
//! library's [`serve`]) or one of the offline tools (`tools/`, in this binary only).

mod tools;

use clap::Parser;
use delta_server::cli::{Cli, Command};
use delta_server::{emulator, serve};

use tools::{bench_sim, calibrate, kinematics, report, tune};

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        None => serve::run(cli.serve),
        Some(Command::Serve(args)) => serve::run(args),
        Some(Command::Info(robot)) => kinematics::info(&robot),
        Some(Command::Ik(args)) => kinematics::run(kinematics::Direction::Inverse, &args),
        Some(Command::Fk(args)) => kinematics::run(kinematics::Direction::Forward, &args),
        Some(Command::Statics(args)) => kinematics::run(kinematics::Direction::Statics, &args),
        Some(Command::Report(args)) => report::run(&args.robot, &args.haptic_robot, &args.out),
        Some(Command::Tune(args)) => tune::run(&args),
        Some(Command::Calibrate(args)) => calibrate::run(&args),
        Some(Command::Replay(args)) => serve::replay(args),
        Some(Command::EmulateBoard(args)) => emulator::run(&args),
        Some(Command::BenchSim(args)) => bench_sim::run(&args),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("delta-server: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
