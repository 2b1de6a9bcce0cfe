//! Eq. 11 as printed against the restored velocity form, on the simulated plant (sensor noise on,
//! the shipped gains and current limit): what the literal reading does to a step and a hold.

use nalgebra::Vector3;

use crate::robot::{PidForm, RobotDescription};
use crate::scenarios::Rig;
use crate::supervisor::Command;

/// How a 5 mm step settles: the RMS and largest distance to the target, m, and the joints'
/// largest peak-to-peak swing, rad, over the last second of three after the step.
#[derive(Debug, Clone, Copy)]
struct Settled {
    rms: f64,
    max: f64,
    swing: f64,
    paused_cycles: usize,
}

fn step(form: PidForm) -> Settled {
    let mut robot = RobotDescription::vca_delta();
    robot.control.pid_form = form;
    assert!(robot.simulation.noise, "the sensors' noise is on");
    let mut rig = Rig::new(&robot, 1000.0).expect("rig");
    // As printed, the joints swing tens of counts and reverse within a cycle or two: the
    // plausibility monitor would stop them (a frozen-encoder look), and this test is about the
    // swing.
    rig.supervisor = rig.supervisor.without_plausibility();
    rig.run(1.0);
    let target = rig.supervisor.home() + Vector3::new(0.0, 0.0, -5e-3);
    rig.apply(Command::Target(target)).expect("target");
    rig.run(2.0);
    let (mut sq, mut max, mut n) = (0.0, 0.0f64, 0.0);
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    let mut paused_cycles = 0;
    rig.run_with(1.0, |s| {
        let d = (Vector3::from(s.ee) - target).norm();
        sq += d * d;
        max = max.max(d);
        n += 1.0;
        for i in 0..3 {
            lo[i] = lo[i].min(s.joints[i].theta);
            hi[i] = hi[i].max(s.joints[i].theta);
        }
        paused_cycles += usize::from(s.joints.iter().any(|j| j.paused));
    });
    let swing = (0..3).map(|i| hi[i] - lo[i]).fold(0.0, f64::max);
    Settled {
        rms: (sq / n).sqrt(),
        max,
        swing,
        paused_cycles,
    }
}

#[test]
fn eq_11_as_printed_oscillates_where_the_restored_form_settles() {
    let count = std::f64::consts::TAU / 8000.0;
    let restored = step(PidForm::Restored);
    let printed = step(PidForm::AsPrinted);
    println!("restored:   {restored:?}\nas printed: {printed:?}");
    // Restored: at rest within the dead band (a count or so off, no swing), the limit quiet.
    assert!(
        restored.rms < 0.2e-3 && restored.max < 0.3e-3,
        "{restored:?}"
    );
    assert!(restored.swing <= 2.0 * count, "{restored:?}");
    assert_eq!(restored.paused_cycles, 0);
    // As printed: the P term integrates and the I term double-integrates, so the joints cycle
    // tens of counts around the target (measured: 61 counts peak to peak, 1.0 mm RMS), the
    // current limit pausing them through most of the cycle.
    assert!(printed.swing > 25.0 * count, "{printed:?}");
    assert!(printed.rms > 5.0 * restored.rms, "{printed:?}");
    assert!(printed.paused_cycles > 100, "{printed:?}");
}
