//! Property and example tests of the kinematics against each other and against geometry.

use nalgebra::Vector3;
use proptest::prelude::*;

use super::*;
use crate::robot::RobotDescription;

fn kinematics() -> DeltaKinematics {
    DeltaKinematics::new(&RobotDescription::vca_delta().geometry)
}

fn home() -> Vector3<f64> {
    kinematics().home().expect("home").p
}

/// A point in a box that covers the whole workspace of the shipped robot (and some outside it).
fn near_home() -> impl Strategy<Value = Vector3<f64>> {
    (-0.03..0.03f64, -0.03..0.03f64, -0.02..0.02f64)
        .prop_map(|(x, y, z)| home() + Vector3::new(x, y, z))
}

fn stroke() -> impl Strategy<Value = [f64; 3]> {
    let [lo, hi] = RobotDescription::vca_delta().geometry.joint_range;
    [lo..=hi, lo..=hi, lo..=hi]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn forward_inverts_inverse(p in near_home()) {
        let k = kinematics();
        let Ok(pose) = k.inverse(&p) else { return Ok(()) };
        let back = k.forward(&pose.theta()).expect("forward of a solved pose");
        prop_assert!((back.p - p).norm() < 1e-9, "|FK(IK(p)) - p| = {:e}", (back.p - p).norm());
    }

    #[test]
    fn inverse_inverts_forward(theta in stroke()) {
        let k = kinematics();
        let pose = k.forward(&theta).expect("whole stroke is assembled");
        let back = k.inverse(&pose.p).expect("inverse of an assembled pose");
        for i in 0..3 {
            prop_assert!((back.legs[i].theta1 - theta[i]).abs() < 1e-9);
            prop_assert!((back.legs[i].theta2() - pose.legs[i].theta2()).abs() < 1e-9);
            prop_assert!((back.legs[i].theta3() - pose.legs[i].theta3()).abs() < 1e-9);
        }
    }

    #[test]
    fn links_keep_their_lengths(p in near_home()) {
        let k = kinematics();
        let g = *k.geometry();
        let Ok(pose) = k.inverse(&p) else { return Ok(()) };
        for (i, leg) in pose.legs.iter().enumerate() {
            prop_assert!(((leg.elbow - leg.base).norm() - g.l1).abs() < 1e-12);
            prop_assert!(((leg.platform - leg.elbow).norm() - g.l2).abs() < 1e-12);
            prop_assert!(((leg.platform - p).norm() - g.platform_radius()).abs() < 1e-12);
            // The paper's angles rebuild the lower link: in-plane angle θ1 + θ2, out of plane θ3.
            let f = &k.legs()[i];
            let lower = g.l2 * (leg.theta3().cos()
                * ((leg.theta1 + leg.theta2()).cos() * f.u + (leg.theta1 + leg.theta2()).sin() * Vector3::z())
                + leg.theta3().sin() * f.w);
            prop_assert!((leg.elbow + lower - leg.platform).norm() < 1e-12);
        }
    }

    #[test]
    fn jacobian_matches_finite_differences(theta in stroke()) {
        let k = kinematics();
        let pose = k.assemble(&theta).expect("pose");
        let j = k.jacobian(&pose).expect("jacobian");
        let h = 1e-6;
        for c in 0..3 {
            let (mut plus, mut minus) = (theta, theta);
            plus[c] += h;
            minus[c] -= h;
            let fd = (k.assemble(&plus).expect("plus").p - k.assemble(&minus).expect("minus").p) / (2.0 * h);
            let err = (fd - j.column(c)).norm();
            prop_assert!(err < 1e-7 * j.column(c).norm().max(1e-3), "column {c}: error {err:e}");
        }
    }

    #[test]
    fn joint_torques_do_the_same_work(theta in stroke(), f in (-5.0..5.0f64, -5.0..5.0f64, -5.0..5.0f64)) {
        // Virtual work: F·δp = τ·δθ for any small joint motion.
        let k = kinematics();
        let pose = k.assemble(&theta).expect("pose");
        let force = Vector3::new(f.0, f.1, f.2);
        let tau = k.joint_torques(&pose, &force).expect("torques");
        let dtheta = Vector3::new(1e-7, -2e-7, 1.5e-7);
        let moved = k.assemble(&[theta[0] + dtheta.x, theta[1] + dtheta.y, theta[2] + dtheta.z]).expect("moved");
        let work_platform = force.dot(&(moved.p - pose.p));
        let work_joints = tau.dot(&dtheta);
        prop_assert!((work_platform - work_joints).abs() < 1e-12 + 1e-5 * work_joints.abs());
    }

    #[test]
    fn clamped_targets_are_reachable(to in near_home()) {
        let k = kinematics();
        let from = home();
        let c = k.clamp_towards(&from, &to).expect("home is reachable");
        prop_assert!(k.is_reachable(&c.p));
        prop_assert_eq!(c.clamped, !k.is_reachable(&to));
        if c.clamped {
            // Just past the clamped point, along the motion, is out of the workspace.
            let beyond = c.p + (to - from).normalize() * 1e-6;
            prop_assert!(!k.is_reachable(&beyond));
        }
    }
}

#[test]
fn a_far_off_goal_clamps_to_the_edge_not_to_the_start() {
    // Bisecting the whole segment to 1e308 m never probes inside the workspace: the clamp must cut
    // the segment to the workspace's reach first.
    let k = kinematics();
    let from = home();
    for to in [
        Vector3::new(1e308, 0.0, from.z),
        Vector3::new(-1e308, 1e308, -1e308),
        Vector3::new(f64::MAX, 0.0, 0.0),
        from + Vector3::new(0.0, 0.5, 0.0),
    ] {
        let c = k.clamp_towards(&from, &to).expect("home is reachable");
        assert!(c.clamped);
        assert!(k.is_reachable(&c.p));
        assert!(
            (c.p - from).norm() > 5e-3,
            "moved towards {to:?}: {:?}",
            c.p
        );
        let direction = (to / to.amax() - from / to.amax()).normalize();
        assert!(
            ((c.p - from).normalize() - direction).norm() < 1e-9,
            "along the motion"
        );
        assert!(!k.is_reachable(&(c.p + direction * 1e-6)), "on the edge");
    }
    assert!(
        k.clamp_towards(&from, &Vector3::new(f64::NAN, 0.0, 0.0))
            .is_err()
    );
    assert!(
        k.clamp_towards(&from, &Vector3::new(f64::INFINITY, 0.0, 0.0))
            .is_err()
    );
}

#[test]
fn home_is_on_the_axis_at_mid_stroke() {
    let k = kinematics();
    let pose = k.home().expect("home");
    assert!(
        pose.p.x.abs() < 1e-12 && pose.p.y.abs() < 1e-12,
        "{:?}",
        pose.p
    );
    assert!(pose.p.z > 0.0, "the platform is above the base");
    for leg in &pose.legs {
        assert!((leg.theta1 - k.geometry().mid_stroke()).abs() < 1e-12);
        assert!(
            leg.theta3().abs() < 1e-12,
            "symmetric pose: lower links in their leg planes"
        );
    }
}

#[test]
fn the_papers_4mm_circle_fits_with_margin() {
    // Design requirement of the shipped robot (see the comment in vca-delta.toml).
    let k = kinematics();
    let [lo, hi] = k.geometry().joint_range;
    let margin = 4f64.to_radians();
    for step in 0..360 {
        let a = f64::from(step).to_radians();
        let p = home() + 0.004 * Vector3::new(a.cos(), a.sin(), 0.0);
        let pose = k.inverse(&p).expect("circle is reachable");
        for t in pose.theta() {
            assert!(
                t > lo + margin && t < hi - margin,
                "θ1 = {}° at {step}°",
                t.to_degrees()
            );
        }
    }
}

#[test]
fn errors_are_typed() {
    let k = kinematics();
    let far = home() + Vector3::new(0.0, 0.0, 1.0);
    assert!(matches!(
        k.inverse(&far),
        Err(KinematicsError::Unreachable { .. })
    ));
    let nan = Vector3::new(f64::NAN, 0.0, 0.1);
    assert!(matches!(
        k.inverse(&nan),
        Err(KinematicsError::NonFinite { .. })
    ));
    assert!(matches!(
        k.forward(&[f64::INFINITY, 0.0, 0.0]),
        Err(KinematicsError::NonFinite { .. })
    ));
    // Geometrically reachable, but only with θ1 past the stroke.
    let low = home() - Vector3::new(0.0, 0.0, 0.015);
    match k.inverse(&low) {
        Err(KinematicsError::OutsideJointRange { theta, min, .. }) => assert!(theta < min),
        other => panic!("expected OutsideJointRange, got {other:?}"),
    }
    assert!(matches!(
        k.forward(&[0.5, 0.1, 0.1]),
        Err(KinematicsError::OutsideJointRange { leg: 0, .. })
    ));
    // ... which `assemble` still poses.
    assert!(k.assemble(&[0.3, 0.1, 0.1]).is_ok());
}

#[test]
fn singularities_are_refused() {
    let mut g = RobotDescription::vca_delta().geometry;
    // Lower links just long enough to meet: they lie flat and coplanar at mid-stroke.
    let mid = g.mid_stroke();
    g.l2 = g.base_radius() + g.l1 * mid.cos() - g.platform_radius() + 1e-9;
    let k = DeltaKinematics::new(&g);
    match k.home() {
        Err(KinematicsError::NearSingular {
            kind: Singularity::Parallel,
            ..
        }) => {}
        other => panic!("expected a parallel singularity, got {other:?}"),
    }

    // A leg stretched straight: T_0 at distance l1 + l2 from B_0 in the leg plane.
    let k = kinematics();
    let g = *k.geometry();
    let reach = g.l1 + g.l2;
    let dir = Vector3::new(0.3f64.cos(), 0.0, 0.3f64.sin());
    let p = k.legs()[0].base + reach * dir - g.platform_radius() * Vector3::x();
    match k.inverse_leg(0, &p) {
        Err(KinematicsError::NearSingular {
            kind: Singularity::Serial,
            leg: Some(0),
            ..
        }) => {}
        other => panic!("expected a serial singularity, got {other:?}"),
    }
}

#[test]
fn error_messages_read_well() {
    let e = KinematicsError::OutsideJointRange {
        leg: 1,
        theta: 0.3,
        min: 0.0,
        max: 0.2617993877991494,
    };
    assert_eq!(
        e.to_string(),
        "leg 1 would need θ1 = 17.189° (0.30000 rad), outside its range [0.000°, 15.000°]"
    );
}
