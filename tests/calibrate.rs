//! `delta-server calibrate --driver serial:PATH` against the board emulator on a real
//! pseudo-terminal: the sweep runs in the server's control loop through the serial driver, the
//! board model's joint loop tracking its setpoints over the link, in real time (about 20 s), and
//! the description it writes carries the fit.

use delta_core::robot::RobotDescription;

use crate::common::board::Emulator;
use crate::common::{machine, run};

#[test]
fn calibrate_sweeps_the_emulated_board_over_the_serial_link_and_writes_the_fit() {
    // Alone: 20 s of a real-time loop over a link whose timing is the fit's input. On a cold CI
    // machine, beside the other tests, the loop fell back to 200 Hz and fitted M 8% and k 16% low
    // with 120-175 mA residuals: a starved loop, not the link's model.
    let _machine = machine::alone();
    let out = std::env::temp_dir().join(format!("delta-serial-cal-{}.toml", std::process::id()));
    let path = out.to_str().expect("utf-8");
    let emulator = Emulator::start(&[]);
    let port = format!("serial:{}", emulator.link.display());
    // One pass of each line: the sweep's 10 moves, 18 s of loop time. A lenient link timeout, as
    // in serial.rs, and a lenient board watchdog: this test shares a loaded machine, whose stall
    // once tripped the board's default 50 ms (the emulator on time, the server silent), and what
    // it checks is the fit.
    let output = run(&[
        "calibrate",
        "--driver",
        &port,
        "--link-timeout-ms",
        "1000",
        "--watchdog-ms",
        "500",
        "--repeats",
        "1",
        "--out",
        path,
    ]);
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "failed: {}\n{stdout}",
        String::from_utf8_lossy(&output.stderr)
    );
    println!("{stdout}");
    for word in [
        "in real time",
        "The sweep ran at",
        "10 moves",
        "described `[plant]`",
        "| 2 |",
        "wrote",
    ] {
        assert!(stdout.contains(word), "missing {word}: {stdout}");
    }
    let written = std::fs::read_to_string(&out).expect("written");
    let _ = std::fs::remove_file(&out);
    let fitted = RobotDescription::from_toml(&written).expect("the written description loads");
    let c = fitted.calibration.expect("[calibration]");
    // The emulator's plant: the description's `[plant]`.
    let robot = RobotDescription::vca_delta();
    let p = &robot.plant;
    for j in 0..3 {
        let m = robot.actuator.torque_constant * (1.0 + p.torque_constant[j]);
        let k = robot.spring.stiffness * (1.0 + p.spring_rate[j]);
        let (dm, dk) = (c.torque_constant[j] / m - 1.0, c.spring_rate[j] / k - 1.0);
        println!(
            "joint {j}: M {:.4} against {m:.4} ({:+.1}%), k {:.1} against {k:.1} ({:+.1}%)",
            c.torque_constant[j],
            dm * 100.0,
            c.spring_rate[j],
            dk * 100.0
        );
        // Over the link the joint loop runs in the server (`--inner-loop pc`, 250 Hz, or the
        // fastest slower rate the link's round trip admits) and each sample pairs the current
        // with the PWM the board says it applied from that tick on, at the board's time (the
        // state's `pwm_applied`, `board_time_us`), each PWM taken to land a round trip after its
        // sample. What is left is not yet the 5%: M within ±12% over 8 runs at 200 and
        // 250 Hz, mostly ±5% (docs/MODELS.md, "Calibration over the serial link"). This checks
        // 25% (that spread twice over, with room for a loaded machine): what it asserts is that
        // the sweep runs over the link and fits the plant it drives, not the fit's accuracy, which
        // the simulator's test holds to 5%. A fit that fails outright, or fits a sign or a scale
        // wrong, still fails it.
        assert!(dm.abs() < 0.25 && dk.abs() < 0.25, "joint {j}: {dm} {dk}");
        // The resistance is what the voltage is mostly made of: as the simulator's sweep has it.
        let r =
            robot.actuator.resistance * (1.0 + p.resistance[j]) / (1.0 + p.current_gain_error[j]);
        let resistance: f64 = stdout
            .lines()
            .find(|l| l.starts_with(&format!("| {j} | ")))
            .and_then(|l| l.split('|').nth(6))
            .and_then(|c| c.trim().parse().ok())
            .expect("the table's R/gain");
        println!("joint {j}: R/gain {resistance:.3} against {r:.3}");
        assert!(
            (resistance / r - 1.0).abs() < 0.03,
            "joint {j}: R {resistance} against {r}"
        );
    }
}
