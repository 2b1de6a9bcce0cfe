use delta_core::protocol::{Compliance, JointState, JointStatus, Snapshot};
use delta_core::robot::RobotDescription;

use super::*;

fn state(t: f64, current: f64, status: JointStatus) -> State {
    let joint = JointState {
        current,
        current_expected: 0.4,
        status,
        ..JointState::default()
    };
    State::from(Snapshot {
        t,
        compliance: Compliance {
            enabled: true,
            margin: 0.3,
        },
        joints: [joint; 3],
        ..Snapshot::default()
    })
}

fn currents(h: &History, joint: usize) -> Vec<f32> {
    h.rows(0..h.len())
        .map(|r| r.get(Channel::Current(joint)))
        .collect()
}

#[test]
fn only_the_last_thirty_seconds_are_kept() {
    let mut h = History::default();
    for i in 0..=3600 {
        h.push(&state(f64::from(i) / 60.0, 0.4, JointStatus::Tracking));
    }
    assert_eq!(h.latest_t(), Some(60.0));
    assert_eq!(h.len(), 1801, "30 s at 60 Hz, both ends included");
    assert!(h.row(0).is_some_and(|r| r.t >= 30.0 - 1e-9));
    let w = h.window(60.0, 2.0);
    assert_eq!(w.len(), 121, "the last 2 s");
    assert!(h.rows(w).all(|r| r.t >= 58.0 - 1e-9));
}

#[test]
fn an_hour_costs_what_a_minute_does() {
    let mut h = History::default();
    let start = h.heap_bytes();
    let one = |k: u64| TraceSample {
        seq: k,
        t: k as f64 * 1e-3,
        t_ns: 0,
        current: [0.4; 3],
        current_expected: [0.4; 3],
        theta: [0.1; 3],
        pwm: [0; 3],
    };
    let feed = |h: &mut History, from: u64, to: u64| {
        let mut k = from;
        while k < to {
            let samples = (k..(k + 33).min(to)).map(one).collect();
            h.push_traces(&TraceBatch { samples, lost: 0 });
            k += 33;
        }
    };
    feed(&mut h, 0, 60_000);
    let minute = (h.heap_bytes(), h.len());
    feed(&mut h, 60_000, 3_600_000);
    let hour = (h.heap_bytes(), h.len());
    assert_eq!(minute, hour, "bytes and samples after a minute and an hour");
    assert_eq!(start, hour.0, "allocated once, when made");
    assert!(hour.1 <= CAPACITY && hour.1 >= CAPACITY - 1, "{}", hour.1);
    assert!(hour.0 <= CAPACITY * 160, "{} bytes", hour.0);
}

#[test]
fn a_restart_starts_again_and_repeats_replace() {
    let mut h = History::default();
    h.push(&state(5.0, 0.4, JointStatus::Tracking));
    h.push(&state(5.0, 0.5, JointStatus::Tracking));
    assert_eq!(h.len(), 1);
    assert_eq!(currents(&h, 1), [0.5]);
    h.push(&state(0.1, 0.4, JointStatus::Tracking));
    assert_eq!((h.len(), h.latest_t()), (1, Some(0.1)));
    h.push(&state(f64::NAN, 0.4, JointStatus::Tracking));
    assert_eq!(h.len(), 1);
}

#[test]
fn the_band_follows_the_margin_and_vanishes_when_off() {
    let mut h = History::default();
    h.push(&state(0.0, 0.6, JointStatus::Limiting));
    let mut off = state(0.1, 0.4, JointStatus::Tracking);
    off.compliance.enabled = false;
    h.push(&off);
    let (on, off) = (h.row(0).expect("row"), h.row(1).expect("row"));
    assert!((on.get(Channel::BandLow(2)) - 0.1).abs() < 1e-6);
    assert!((on.get(Channel::BandHigh(2)) - 0.7).abs() < 1e-6);
    assert!(off.get(Channel::BandLow(2)).is_nan() && off.get(Channel::BandHigh(2)).is_nan());
    assert_eq!((on.limiting, off.limiting), ([true; 3], [false; 3]));
}

#[test]
fn states_fill_every_channel() {
    let mut s = state(1.0, 0.5, JointStatus::Tracking);
    s.joints[1].theta = 0.2;
    s.joints[1].theta_target = 0.25;
    s.ee = [0.001, 0.002, 0.15];
    s.target = [0.0, 0.0, 0.149];
    s.force_ext = [1.0, -2.0, 3.0];
    let mut h = History::default();
    h.push(&s);
    let r = h.latest().expect("row");
    assert_eq!(r.get(Channel::Angle(1)), 0.2);
    assert_eq!(r.get(Channel::AngleTarget(1)), 0.25);
    assert_eq!(r.get(Channel::Position(2)), 0.15);
    assert_eq!(r.get(Channel::Target(2)), 0.149);
    assert_eq!(r.get(Channel::ForceExt(1)), -2.0);
    assert_eq!(
        r.get(Channel::ForceWall),
        0.0,
        "position mode renders no wall"
    );
}

#[test]
fn the_wall_pushes_in_the_haptic_modes() {
    let mut s = state(1.0, 0.5, JointStatus::Tracking);
    s.mode = Mode::Impedance;
    s.wall = Wall {
        enabled: true,
        z: 0.15,
        stiffness: 1500.0,
        damping: 2.0,
        inertia: 0.0,
    };
    s.ee = [0.0, 0.0, 0.148];
    let mut h = History::default();
    h.push(&s);
    let r = h.latest().expect("row");
    assert!(
        (r.get(Channel::ForceWall) - 3.0).abs() < 1e-4,
        "k δ = 1500 × 2 mm"
    );
    // 1 mm deeper in 0.1 s: moving down at 10 mm/s adds b × 0.01 = 0.02 N.
    s.t = 1.1;
    s.ee[2] = 0.147;
    h.push(&s);
    let r = h.latest().expect("row");
    assert!((r.get(Channel::ForceWall) - 4.52).abs() < 1e-3, "{r:?}");
}

fn batch(from: u64, n: u64, current: f64) -> TraceBatch {
    TraceBatch {
        samples: (from..from + n)
            .map(|k| TraceSample {
                seq: k,
                t: k as f64 * 1e-3,
                t_ns: 0,
                current: [current; 3],
                current_expected: [0.4; 3],
                theta: [0.0; 3],
                pwm: [0; 3],
            })
            .collect(),
        lost: 0,
    }
}

#[test]
fn traces_take_over_from_states_and_keep_thirty_seconds_at_a_kilohertz() {
    let mut h = History::default();
    h.push(&state(0.5, 0.4, JointStatus::Limiting));
    assert!(!h.traced());
    // 32 s of 1 kHz samples in 33-sample batches, states in between at their own times.
    let mut k = 0;
    while k < 32_000 {
        h.push_traces(&batch(k, 33, 0.5));
        k += 33;
        h.push(&state(k as f64 * 1e-3, 9.9, JointStatus::Limiting));
    }
    assert!(h.traced());
    assert!(
        (29_990..=CAPACITY).contains(&h.len()),
        "30 s at 1 kHz: {}",
        h.len()
    );
    assert!(
        currents(&h, 0).iter().all(|&c| c == 0.5),
        "only trace samples"
    );
    assert!(h.rows(0..h.len()).all(|r| r.limiting == [true; 3]));
    let first = h.row(0).expect("row");
    assert!(
        (first.get(Channel::BandHigh(0)) - 0.7).abs() < 1e-6,
        "band from the states"
    );
    // The traces stop; the states carry on and, a second later, feed the plots again.
    let last = h.latest_t().expect("samples");
    h.push(&state(last + 0.5, 0.45, JointStatus::Tracking));
    assert!(h.traced());
    h.push(&state(last + 1.5, 0.45, JointStatus::Tracking));
    assert!(!h.traced());
    assert_eq!(currents(&h, 0).last(), Some(&0.45));
    h.push_traces(&TraceBatch {
        samples: Vec::new(),
        lost: 3,
    });
    assert!(!h.traced(), "an empty batch changes nothing");
}

#[test]
fn trace_angles_give_the_end_effector_through_the_kinematics() {
    let robot = RobotDescription::vca_delta();
    let kin = DeltaKinematics::new(&robot.geometry);
    let theta = [0.1, 0.15, 0.2];
    let expected = kin.forward(&theta).expect("pose").p;
    let mut h = History::default();
    let mut s = state(0.0, 0.4, JointStatus::Tracking);
    s.ee = [9.0; 3];
    h.push(&s);
    let mut b = batch(1, 2, 0.4);
    b.samples[0].theta = theta;
    h.push_traces(&b);
    assert_eq!(h.row(0).map(|r| r.get(Channel::Position(0))), Some(9.0));
    h.set_kinematics(Some(kin));
    b.samples[0].t = 0.01;
    b.samples[1].t = 0.011;
    h.push_traces(&b);
    let r = h.row(2).expect("row");
    for a in 0..3 {
        assert!((f64::from(r.get(Channel::Position(a))) - expected[a]).abs() < 1e-6);
    }
}

#[test]
fn a_faster_loop_is_thinned_to_fit() {
    let mut h = History::default();
    let one = batch(0, 1, 0.4).samples[0];
    let fast = TraceBatch {
        samples: (0..130_000)
            .map(|k| TraceSample {
                t: f64::from(k) * 2.5e-4,
                ..one
            })
            .collect(),
        lost: 0,
    };
    h.push_traces(&fast);
    assert!(h.len() <= CAPACITY);
    let span = h.latest_t().unwrap_or(0.0) - h.row(0).map_or(0.0, |r| r.t);
    assert!(span >= WINDOW_S - 0.01, "{span}");
}
