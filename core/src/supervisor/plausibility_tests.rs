//! The plausibility monitor against the simulator acting out each fault: detection time in loop
//! cycles from onset (the cycle after the fault was injected is cycle 1), zero current after, no
//! trip in the circle, jog, push and wall runs.

use nalgebra::Vector3;

use super::{Command, FaultKind, Mode, ModeRequest, Snapshot, Supervisor, TrajectoryRequest};
use crate::driver::{Driver, SimControls};
use crate::injection::{FaultFilter, InjectedFault};
use crate::robot::RobotDescription;
use crate::sim::SimDriver;
use crate::supervisor::WallRequest;

const DT: f64 = 1e-3;

struct Bench {
    sup: Supervisor,
    sim: SimDriver,
    last: Option<Snapshot>,
}

impl Bench {
    fn new(robot: &RobotDescription) -> Self {
        let mut b = Self {
            sup: Supervisor::new(robot).expect("supervisor"),
            sim: SimDriver::new(robot),
            last: None,
        };
        b.run(1.5);
        assert_eq!(b.faults(), 0, "power-on trips: {:?}", b.last);
        b
    }

    fn vca() -> Self {
        Self::new(&RobotDescription::vca_delta())
    }

    fn cycle(&mut self) -> &Snapshot {
        let s = self.sup.cycle(&mut self.sim as &mut dyn Driver, DT);
        self.last.insert(s)
    }

    fn faults(&self) -> usize {
        usize::from(self.last.as_ref().is_some_and(|s| s.fault.is_some()))
    }

    /// Runs `seconds`; the cycles that ended with a fault latched.
    fn run(&mut self, seconds: f64) -> usize {
        let mut faulted = 0;
        for _ in 0..(seconds / DT).round() as usize {
            if let Some(f) = &self.cycle().fault {
                if faulted == 0 {
                    eprintln!("FAULT: {}", f.message);
                }
                faulted += 1;
            }
        }
        faulted
    }

    fn apply(&mut self, c: Command) {
        self.sup.apply(c, &mut self.sim).expect("accepted");
    }

    fn circle(&mut self) {
        self.apply(Command::Trajectory(TrajectoryRequest::Circle {
            center: None,
            radius: 0.004,
            period: 0.5,
            revolutions: None,
        }));
    }

    /// Injects `fault` and runs until a fault latches: the cycles it took, at most `limit`.
    fn detect(&mut self, fault: InjectedFault, limit: usize) -> Option<usize> {
        self.apply(Command::Inject(fault));
        (1..=limit).find(|_| self.cycle().fault.is_some())
    }

    /// After a detection: the fault names the joint and kind, and the coils carry no current
    /// once the coil's time constant has passed.
    fn assert_safe(&mut self, kind: FaultKind, joint: usize) {
        let fault = self.last.as_ref().and_then(|s| s.fault.clone());
        let fault = fault.expect("a fault");
        assert_eq!((fault.kind, fault.joint), (kind, Some(joint)), "{fault:?}");
        self.run(0.01);
        let s = self.last.as_ref().expect("state");
        for (i, j) in s.joints.iter().enumerate() {
            assert_eq!(j.pwm, 0, "joint {i} commanded");
            assert!(
                self.sim.plant().current()[i].abs() < 1e-3,
                "joint {i} carries {} A",
                self.sim.plant().current()[i]
            );
        }
    }
}

/// Detection cycles of `fault` on joint 0 injected at several phases of the 4 mm circle at a
/// 0.5 s period; returns the worst over the onsets where the joint moves (a stuck encoder at a
/// joint's turning point cannot show until it would have counted).
fn on_the_circle(fault: InjectedFault, kind: FaultKind, moving_only: bool) -> usize {
    let mut worst = 0;
    for phase in 0..8 {
        let mut b = Bench::vca();
        b.circle();
        assert_eq!(b.run(0.5 + f64::from(phase) * 0.0625), 0, "no trip before");
        let speed = b.sim.plant().omega()[0].abs();
        if moving_only && speed < 0.2 {
            continue;
        }
        let cycles = b.detect(fault, 2000);
        let cycles = cycles.unwrap_or_else(|| panic!("{fault:?} at phase {phase} not detected"));
        eprintln!("{fault:?}: phase {phase} (joint 0 at {speed:.2} rad/s): {cycles} cycles");
        b.assert_safe(kind, 0);
        worst = worst.max(cycles);
    }
    worst
}

#[test]
fn a_jumping_encoder_is_caught_within_10_cycles() {
    let fault = InjectedFault::EncoderJump {
        joint: 0,
        counts: 40,
    };
    let worst = on_the_circle(fault, FaultKind::PlausibilityEncoder, false);
    assert!(worst <= 10, "{worst} cycles");
}

#[test]
fn a_stuck_encoder_is_caught_within_10_cycles() {
    let fault = InjectedFault::EncoderStuck { joint: 0 };
    let worst = on_the_circle(fault, FaultKind::PlausibilityEncoder, true);
    assert!(worst <= 10, "{worst} cycles");
}

/// At a joint's turning point a stuck encoder cannot show until the joint would have counted;
/// check 2b catches it once its target has left the frozen count 12 counts behind (measured: 45
/// and 47 cycles at the circle's two turning points of joint 0, at 0.03 and 0.01 rad/s), where it
/// was not caught within 2 s before. Every onset on the circle, moving or turning, is caught.
#[test]
fn a_stuck_encoder_at_a_turning_point_is_caught_once_its_target_has_left_it() {
    let fault = InjectedFault::EncoderStuck { joint: 0 };
    let worst = on_the_circle(fault, FaultKind::PlausibilityEncoder, false);
    assert!(worst <= 60, "{worst} cycles");
}

#[test]
fn an_open_coil_is_caught_within_10_cycles() {
    let fault = InjectedFault::CoilOpen { joint: 0 };
    let worst = on_the_circle(fault, FaultKind::PlausibilityCurrent, false);
    assert!(worst <= 10, "{worst} cycles");
}

#[test]
fn a_saturated_driver_is_caught_within_10_cycles() {
    let fault = InjectedFault::DriverSaturated { joint: 0 };
    let worst = on_the_circle(fault, FaultKind::PlausibilityCurrent, false);
    assert!(worst <= 10, "{worst} cycles");
}

/// Through the test signal (`test_signal.rs`): the count stands still through three of its swings.
#[test]
fn a_stuck_current_sensor_is_caught_within_10_cycles() {
    let fault = InjectedFault::CurrentSensorStuck { joint: 0 };
    let worst = on_the_circle(fault, FaultKind::PlausibilityCurrent, false);
    assert!(worst <= 10, "{worst} cycles");
}

#[test]
fn a_stalled_link_is_caught_at_once_and_reset_waits_for_it_to_go() {
    let mut b = Bench::vca();
    b.circle();
    b.run(0.6);
    let cycles = b.detect(InjectedFault::LinkStall, 100).expect("detected");
    assert!(cycles <= 1, "{cycles} cycles");
    assert!(b.sup.apply(Command::Reset, &mut b.sim).is_err());
    b.sim.clear(&FaultFilter::ALL);
    b.run(0.1);
    b.apply(Command::Reset);
    b.run(0.1);
    assert_eq!(b.faults(), 0, "{:?}", b.last);
}

#[test]
fn reset_is_refused_while_the_fault_is_acted_out_and_clears_it_after() {
    let mut b = Bench::vca();
    b.circle();
    b.run(0.6);
    b.detect(InjectedFault::CoilOpen { joint: 1 }, 100)
        .expect("detected");
    let refused = b.sup.apply(Command::Reset, &mut b.sim);
    assert!(
        matches!(refused, Err(super::CommandError::FaultPresent { .. })),
        "{refused:?}"
    );
    b.run(0.1);
    assert!(b.faults() == 1, "still latched");
    b.apply(Command::ClearFaults(FaultFilter::ALL));
    b.run(0.1);
    b.apply(Command::Reset);
    assert_eq!(b.run(1.0), 0, "{:?}", b.last);
}

#[test]
fn a_drifting_current_sensor_is_caught_within_100_cycles_of_the_threshold() {
    let mut b = Bench::vca();
    b.circle();
    b.run(0.6);
    let rate = 5.0;
    let threshold = b.sup.plausibility.thresholds().current_mean;
    let cycles = b
        .detect(
            InjectedFault::CurrentSensorDrift {
                joint: 0,
                amps_per_s: rate,
            },
            1000,
        )
        .expect("detected");
    let past = cycles as f64 - threshold / rate / DT;
    eprintln!("drift at {rate} A/s: {cycles} cycles from onset, {past} after the threshold");
    assert!(past <= 100.0, "{past} cycles after the threshold");
    b.assert_safe(FaultKind::PlausibilityCurrent, 0);
}

/// The circle, jogs, pushes and the wall, several seconds each: the monitor never trips.
#[test]
fn no_trip_in_the_circle_jog_push_and_wall_runs() {
    let mut trips = 0;
    let mut b = Bench::vca();
    b.circle();
    trips += b.run(3.0);
    b.apply(Command::Trajectory(TrajectoryRequest::Stop));
    b.run(0.5);
    eprintln!("circle: {trips} faulted cycles");
    let mut b = Bench::vca();
    for d in [
        [2e-3, 0.0, 0.0],
        [0.0, -3e-3, 0.0],
        [0.0, 0.0, 2e-3],
        [-2e-3, 3e-3, -2e-3],
    ] {
        b.apply(Command::Jog(Vector3::from(d)));
        trips += b.run(0.6);
    }
    eprintln!("+ jogs: {trips}");
    let mut b = Bench::vca();
    for f in [
        [10.0, 0.0, 0.0],
        [0.0, 5.0, 0.0],
        [0.0, 0.0, -8.0],
        [-6.0, 4.0, 3.0],
        [0.0; 3],
    ] {
        b.apply(Command::Push(Vector3::from(f)));
        trips += b.run(1.0);
    }
    eprintln!("+ pushes: {trips}");
    for mode in [Mode::Admittance, Mode::Impedance] {
        let mut b = Bench::vca();
        b.apply(Command::Mode(ModeRequest {
            mode,
            mass: None,
            damping: None,
            stiffness: None,
        }));
        let z = b.sup.home().z - 1e-3;
        b.apply(Command::Wall(WallRequest {
            enabled: true,
            z: Some(z),
            stiffness: None,
            damping: None,
            inertia: None,
        }));
        for f in [
            [0.0, 0.0, -5.0],
            [0.0, 0.0, -10.0],
            [3.0, 0.0, -6.0],
            [0.0; 3],
        ] {
            b.apply(Command::Push(Vector3::from(f)));
            trips += b.run(1.0);
        }
        eprintln!("+ wall in {mode:?}: {trips}");
    }
    assert_eq!(trips, 0, "faulted cycles");
}

/// A late cycle (the loop overran: the next cycle's dt covers the time that passed, and the plant
/// moved on for all of it) is no encoder jump: the monitor scales what it expects by the cycle's
/// length.
#[test]
fn late_cycles_on_the_circle_are_no_jump() {
    let mut b = Bench::vca();
    b.circle();
    b.run(0.6);
    for late in [0.005, 0.02, 0.05] {
        let s = b.sup.cycle(&mut b.sim as &mut dyn Driver, late);
        assert!(s.fault.is_none(), "a {late} s cycle: {:?}", s.fault);
        assert_eq!(b.run(0.2), 0, "after a {late} s cycle");
    }
}

/// The simulator behind a link whose telemetry sometimes does not arrive in time: every
/// `every` cycles, `late` cycles in a row get the last frame again (its board clock unchanged)
/// while the plant moves on, as the serial driver does on a loaded PC.
struct LateLink {
    sim: SimDriver,
    last: Option<crate::driver::Measurement>,
    cycle: u32,
    every: u32,
    late: u32,
}

impl Driver for LateLink {
    fn info(&self) -> crate::driver::DriverInfo {
        self.sim.info()
    }

    fn read(
        &mut self,
        period: f64,
    ) -> Result<crate::driver::Measurement, crate::driver::DriverError> {
        let mut m = self.sim.read(period)?;
        self.cycle += 1;
        if let Some(last) = self.last.filter(|_| self.cycle % self.every < self.late) {
            return Ok(last);
        }
        m.board_loop = Some(crate::driver::BoardLoop {
            board_time_us: self.cycle * 1000,
            ..Default::default()
        });
        self.last = Some(m);
        Ok(m)
    }

    fn write(
        &mut self,
        command: &crate::driver::ActuatorCommand,
    ) -> Result<(), crate::driver::DriverError> {
        self.sim.write(command)
    }

    fn sim(&mut self) -> Option<&mut dyn SimControls> {
        self.sim.sim()
    }
}

/// A frame that comes again (no new telemetry this cycle) is no stuck sensor, though its ADC
/// count stands still through the test signal's swings; a stuck sensor still is, between them.
#[test]
fn telemetry_that_comes_late_is_not_judged_again_but_a_stuck_sensor_still_is() {
    let robot = RobotDescription::vca_delta();
    let mut sup = Supervisor::new(&robot).expect("supervisor");
    let mut link = LateLink {
        sim: SimDriver::new(&robot),
        last: None,
        cycle: 0,
        every: 200,
        late: 6,
    };
    let cycle = |sup: &mut Supervisor, link: &mut LateLink| {
        let s = sup.cycle(link as &mut dyn Driver, DT);
        s.fault.map(|f| f.message)
    };
    for _ in 0..1500 {
        assert_eq!(cycle(&mut sup, &mut link), None, "power-on");
    }
    sup.apply(
        Command::Trajectory(TrajectoryRequest::Circle {
            center: None,
            radius: 0.004,
            period: 0.5,
            revolutions: None,
        }),
        &mut link,
    )
    .expect("accepted");
    for n in 0..3000 {
        assert_eq!(cycle(&mut sup, &mut link), None, "cycle {n} of the circle");
    }
    sup.apply(
        Command::Inject(InjectedFault::CurrentSensorStuck { joint: 0 }),
        &mut link,
    )
    .expect("accepted");
    let caught = (1..=400).find(|_| cycle(&mut sup, &mut link).is_some());
    assert!(caught.is_some(), "the stuck sensor was not caught");
}

mod spring;
