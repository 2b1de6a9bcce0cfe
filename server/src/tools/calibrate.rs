//! `delta-server calibrate`: the calibration sweep (`delta_core::calibration`) on the simulated
//! robot as built, the fitted static model beside the plant's own values, the current limit's false
//! trips with the nominal model and with the fitted one, and optionally the robot's TOML written
//! back with a `[calibration]` section.
//!
//! With `--driver serial:PATH` the sweep runs on the board (or the board emulator) in the server's
//! control loop, in real time ([`delta_server::calibration`]); the table then sets the fit beside
//! the description's `[plant]` (which is what the emulator runs, and only a guess for a real
//! board), and the false trips, which need the simulator, are not judged.

use std::path::Path;
use std::process::ExitCode;

use anyhow::Context;
use delta_core::calibration::{Fitted, Options};
use delta_core::driver::Driver;
use delta_core::driver::InnerLoop;
use delta_core::robot::{Calibration, RobotDescription};
use delta_core::scenarios::{calibrate, trips};
use delta_server::calibration::OpenError;

/// At this loop rate and slower, Hz (a period of 4 board ticks or more), the fit takes each PWM
/// to land a round trip after its sample, not at the next sample (`calibration::fit_landing`).
const LANDING_MODEL_BELOW_HZ: f64 = 250.5;
use delta_server::cli::{CalibrateArgs, DriverChoice, InnerLoopArg};
use delta_server::drivers::serial::{SerialDriver, SerialOptions, SerialStartError};

pub fn run(args: &CalibrateArgs) -> anyhow::Result<ExitCode> {
    let robot = delta_assets::resolve(&args.robot.robot)?;
    let options = Options {
        repeats: usize::from(args.repeats),
        ..Options::default()
    };
    let fitted = match &args.driver {
        DriverChoice::Sim => {
            calibrate::run(&robot, options)
                .context("calibration sweep")?
                .0
        }
        DriverChoice::Serial(port) => {
            let estimate =
                delta_core::calibration::Sweep::new(&robot, options)?.duration_estimate();
            println!("Calibration sweep on {port}, in real time: about {estimate:.0} s.");
            // The joint loop in the server, whatever `--inner-loop` says: the board's loop can
            // only report every other tick's PWM (its telemetry runs at half its tick rate), and
            // its PWM alternates tick to tick, so the mean voltage over a move comes out short
            // of the back-EMF (M and k 11-23% low, docs/MODELS.md). With the loop here every
            // telemetry reports the PWM the coils got over the interval it starts.
            if args.serial.inner_loop != InnerLoopArg::Pc {
                println!("The joint loop runs in the server for the sweep (--inner-loop pc).");
            }
            // At --rate if the link's round trip fits its period, else the fastest slower rate
            // of whole board ticks whose period does, down to 100 Hz (a loaded machine's link).
            let mut link = None;
            let open = |rate: f64| -> Result<Box<dyn Driver>, OpenError> {
                let serial_options = SerialOptions {
                    inner_loop: InnerLoop::Pc,
                    ..SerialOptions::from_args(port, &args.serial, rate)
                };
                let driver = SerialDriver::open(&robot, &serial_options).map_err(|e| match e {
                    SerialStartError::Handshake(e) => OpenError::Handshake(e.to_string()),
                    e => OpenError::Other(e.to_string()),
                })?;
                link = Some(driver.round_trip());
                Ok(Box::new(driver))
            };
            let (_, moves, rate) = delta_server::calibration::run_at_fastest(
                &robot,
                open,
                args.rate,
                options,
                |what| eprintln!("calibrate: {what}"),
            )
            .context("calibration sweep over the serial link")?;
            // Each PWM lands about a round trip after the telemetry it was computed from
            // (`Move::means`; the median of the handshake's Pings, which land at every phase of
            // the board's tick). At 250 Hz and slower that is well inside the period, and
            // holding each PWM for the whole period would make M 10-22% low; at 333 and 400 Hz
            // the PWM lands at about the next sample, and the hold is the better measure
            // (docs/MODELS.md, "Calibration over the serial link").
            let rtt = link
                .filter(|r| r.samples > 0 && r.p50.is_finite())
                .context("the link measured no round trip")?;
            let landing = (rate <= LANDING_MODEL_BELOW_HZ).then_some(rtt.p50 * 1e-6);
            let fitted = delta_core::calibration::fit_landing(&robot, &moves, landing)
                .context("calibration fit")?;
            match landing {
                Some(_) => println!(
                    "The sweep ran at {rate:.0} Hz (--rate {:.0}); each PWM taken to land a round \
                     trip (p50 {:.0} µs) after the telemetry it answers.",
                    args.rate, rtt.p50
                ),
                None => println!(
                    "The sweep ran at {rate:.0} Hz (--rate {:.0}); each PWM held to the next sample.",
                    args.rate
                ),
            }
            print_table(&robot, &fitted, "described `[plant]`");
            write_out(args, &robot, &fitted)?;
            return Ok(ExitCode::SUCCESS);
        }
    };
    print_table(&robot, &fitted, "plant");
    let calibrated = fitted.apply_to(&robot);
    let before = trips::unforced(&robot).context("false trips, nominal model")?;
    let after = trips::unforced(&calibrated).context("false trips, calibrated model")?;
    println!(
        "\nThe current limit with nobody touching the robot (27 holds over the workspace and a lap \
         of the 4 mm circle, {} cycles, margin {:.3} A):\n",
        before.cycles, before.margin
    );
    println!("| model | trips | paused cycles | worst hold mismatch, measured − expected (A) |");
    println!("|---|---|---|---|");
    for (name, u) in [("nominal", &before), ("calibrated", &after)] {
        println!(
            "| {name} | {} | {} | {:.4} |",
            u.trips, u.paused_cycles, u.worst_hold_mismatch
        );
    }
    write_out(args, &robot, &fitted)?;
    Ok(ExitCode::SUCCESS)
}

/// `--out`: the description with the fitted `[calibration]`.
fn write_out(
    args: &CalibrateArgs,
    robot: &RobotDescription,
    fitted: &Fitted,
) -> anyhow::Result<()> {
    if let Some(out) = &args.out {
        let source = delta_assets::source_file(&args.robot.robot)?;
        write_calibration(&source, out, &fitted.calibration(), robot.has_spring())?;
        println!("\nwrote {} with its [calibration]", out.display());
    }
    Ok(())
}

/// The fit beside `plant`: the description's `[plant]`, the simulator's (and the emulator's) truth.
fn print_table(robot: &RobotDescription, fitted: &Fitted, plant: &str) {
    let p = &robot.plant;
    println!(
        "Calibration sweep: {} moves, {} samples per joint.\n",
        fitted.moves, fitted.samples
    );
    println!(
        "| joint | M (N·m/A) fitted / {plant} | k (N/m) fitted / {plant} | F0 (N) fitted / {plant} | f (mN·m) fitted / {plant} | R/gain (Ω) | residuals (mV, mA) |"
    );
    println!("|---|---|---|---|---|---|---|");
    for (j, f) in fitted.joints.iter().enumerate() {
        let m = robot.actuator.torque_constant * (1.0 + p.torque_constant[j]);
        let k = robot.spring.stiffness * (1.0 + p.spring_rate[j]);
        println!(
            "| {j} | {:.4} / {m:.4} | {:.1} / {k:.1} | {:+.3} / {:+.3} | {:.2} / {:.2} | {:.3} | {:.1}, {:.1} |",
            f.torque_constant,
            f.spring_rate,
            f.spring_preload,
            p.spring_preload[j],
            f.coulomb_friction * 1e3,
            p.friction.coulomb * 1e3,
            f.resistance,
            f.electrical_rms * 1e3,
            f.load_rms * 1e3
        );
    }
    println!(
        "\nThe fitted preload also absorbs the encoder zero error (plant: {:?} rad), which a sweep \
         cannot tell from it; see docs/MODELS.md.",
        p.encoder_zero
    );
}

/// Writes `source`'s description to `out` with `[calibration]` set (comments and layout kept),
/// and checks that the result loads.
fn write_calibration(
    source: &Path,
    out: &Path,
    c: &Calibration,
    springs: bool,
) -> anyhow::Result<()> {
    let text = std::fs::read_to_string(source)
        .with_context(|| format!("cannot read {}", source.display()))?;
    let mut doc: toml_edit::DocumentMut = text
        .parse()
        .with_context(|| format!("{} is not TOML", source.display()))?;
    let array = |values: [f64; 3], scale: f64| {
        let mut a = toml_edit::Array::new();
        for v in values {
            a.push((v * scale).round() / scale);
        }
        toml_edit::value(a)
    };
    let mut table = toml_edit::Table::new();
    table.decor_mut().set_prefix(
        "\n# Fitted by `delta-server calibrate` from a sweep of slow moves: the static model uses these\n\
         # instead of the nominal torque constant and spring (delta_core::calibration).\n",
    );
    table["torque_constant"] = array(c.torque_constant, 1e5);
    // A robot without springs gets no spring values (they default to none).
    if springs {
        table["spring_rate"] = array(c.spring_rate, 1e2);
        table["spring_preload"] = array(c.spring_preload, 1e4);
    }
    table["coulomb_friction"] = array(c.coulomb_friction, 1e6);
    doc["calibration"] = toml_edit::Item::Table(table);
    let new = doc.to_string();
    RobotDescription::from_toml(&new).context("the written description would not load")?;
    std::fs::write(out, new).with_context(|| format!("cannot write {}", out.display()))
}
