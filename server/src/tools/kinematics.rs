//! `delta-server info | ik | fk | statics`: the kinematics and the static torque model for people and
//! scripts, as JSON lines.

use std::io::{BufRead, Write};
use std::process::ExitCode;

use anyhow::{Context, bail};
use delta_core::kinematics::{DeltaKinematics, Pose};
use delta_core::robot::RobotDescription;
use delta_core::statics::StaticModel;
use delta_server::cli::{KinematicsArgs, RobotArg};
use nalgebra::Vector3;
use serde_json::{Value, json};

/// Which way to solve.
#[derive(Debug, Clone, Copy)]
pub enum Direction {
    /// Position → angles.
    Inverse,
    /// Angles → position.
    Forward,
    /// Position → the torque and current each joint needs to hold it.
    Statics,
}

/// `delta-server info`.
pub fn info(robot: &RobotArg) -> anyhow::Result<ExitCode> {
    let robot = delta_assets::resolve(&robot.robot)?;
    let kinematics = DeltaKinematics::new(&robot.geometry);
    let home = kinematics.home().context("the robot has no home pose")?;
    let g = &robot.geometry;
    let out = json!({
        "robot": robot.name,
        "geometry": {"b": g.b, "t": g.t, "l1": g.l1, "l2": g.l2},
        "joint_range": g.joint_range,
        "home": [home.p.x, home.p.y, home.p.z],
        "mounting": g.mounting,
    });
    println!("{out}");
    Ok(ExitCode::SUCCESS)
}

/// Unit scales for input and output.
struct Units {
    length: f64,
    angle: f64,
}

impl Units {
    fn of(args: &KinematicsArgs) -> Self {
        Self {
            length: if args.mm { 1e3 } else { 1.0 },
            angle: if args.deg {
                180.0 / std::f64::consts::PI
            } else {
                1.0
            },
        }
    }
}

/// `delta-server ik|fk`, with three numbers or one triple per stdin line.
pub fn run(direction: Direction, args: &KinematicsArgs) -> anyhow::Result<ExitCode> {
    let robot = delta_assets::resolve(&args.robot.robot)?;
    let solver = Solver {
        kinematics: DeltaKinematics::new(&robot.geometry),
        statics: StaticModel::new(&robot),
        robot,
        direction,
        units: Units::of(args),
    };
    match args.values.len() {
        3 => {
            let triple = parse_triple(&args.values.join(" "))?;
            let answer = solver.solve(triple)?;
            println!("{answer}");
            Ok(ExitCode::SUCCESS)
        }
        0 => {
            let stdin = std::io::stdin();
            let mut out = std::io::stdout().lock();
            for line in stdin.lock().lines() {
                let line = line.context("reading stdin")?;
                let line = line.trim();
                if line.is_empty() || line.starts_with('#') {
                    continue;
                }
                let answer = parse_triple(line)
                    .and_then(|t| solver.solve(t))
                    .unwrap_or_else(|e| json!({"ok": false, "error": format!("{e:#}")}));
                writeln!(out, "{answer}").context("writing stdout")?;
            }
            Ok(ExitCode::SUCCESS)
        }
        n => bail!("expected three numbers (or none, to read stdin), got {n}"),
    }
}

/// Three numbers separated by spaces or commas.
fn parse_triple(text: &str) -> anyhow::Result<[f64; 3]> {
    let parts: Vec<&str> = text
        .split(|c: char| c.is_whitespace() || c == ',')
        .filter(|s| !s.is_empty())
        .collect();
    let [a, b, c] = parts.as_slice() else {
        bail!("expected three numbers, got {}: `{text}`", parts.len());
    };
    let parse = |s: &str| -> anyhow::Result<f64> {
        let v: f64 = s
            .parse()
            .with_context(|| format!("`{s}` is not a number"))?;
        if !v.is_finite() {
            bail!("`{s}` is not a finite number");
        }
        Ok(v)
    };
    Ok([parse(a)?, parse(b)?, parse(c)?])
}

/// Everything one answer needs.
struct Solver {
    robot: RobotDescription,
    kinematics: DeltaKinematics,
    statics: StaticModel,
    direction: Direction,
    units: Units,
}

impl Solver {
    fn solve(&self, input: [f64; 3]) -> anyhow::Result<Value> {
        let units = &self.units;
        let pose = match self.direction {
            Direction::Inverse | Direction::Statics => self
                .kinematics
                .inverse(&(Vector3::from(input) / units.length))?,
            Direction::Forward => self.kinematics.forward(&input.map(|a| a / units.angle))?,
        };
        let answer = pose_json(&pose, units);
        if !matches!(self.direction, Direction::Statics) {
            return Ok(answer);
        }
        let joints: Vec<Value> = self
            .statics
            .at_pose(&pose)?
            .iter()
            .zip(&pose.legs)
            .map(|(s, leg)| {
                json!({
                    "theta1": leg.theta1 * units.angle,
                    "torque": s.torque,
                    "current": s.current,
                    "link": s.link,
                    "spring": s.spring,
                    "load": s.load,
                })
            })
            .collect();
        Ok(json!({
            "ok": true,
            "p": answer["p"],
            "theta": answer["theta"],
            "torque_constant": self.robot.actuator.joint_torque_constant(),
            "joints": joints,
        }))
    }
}

fn pose_json(pose: &Pose, units: &Units) -> Value {
    let point = |v: &Vector3<f64>| [v.x, v.y, v.z].map(|c| c * units.length);
    let legs: Vec<Value> = pose
        .legs
        .iter()
        .map(|l| {
            json!({
                "theta1": l.theta1 * units.angle,
                "theta2": l.theta2() * units.angle,
                "theta3": l.theta3() * units.angle,
                "base": point(&l.base),
                "elbow": point(&l.elbow),
                "platform": point(&l.platform),
            })
        })
        .collect();
    json!({
        "ok": true,
        "p": point(&pose.p),
        "theta": pose.theta().map(|t| t * units.angle),
        "legs": legs,
    })
}
