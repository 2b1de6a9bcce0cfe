//! How the current limit judges on the robot as built against the ideal plant
//! (`delta_core::scenarios::trips`): false trips with nobody touching the robot, and how far the
//! paper's push grows before the limit acts. Printed, and in `summary.json`.

use delta_core::robot::RobotDescription;
use delta_core::scenarios::trips;
use serde_json::{Value, json};

pub fn write(robot: &RobotDescription) -> anyhow::Result<Value> {
    let mut out = serde_json::Map::new();
    for (label, r) in [
        ("as_built", robot.clone()),
        ("ideal", robot.clone().ideal()),
    ] {
        let u = trips::unforced(&r)?;
        let p = trips::push(&r)?;
        println!(
            "current limit, {label}: {} false trips, {} of {} cycles paused ({} on the circle), \
             worst settled hold misjudged by {:.3} A (margin {:.2} A); push: first trip at {} N, \
             {} ms after it began",
            u.trips,
            u.paused_cycles,
            u.cycles,
            u.circle_paused_cycles,
            u.worst_hold_mismatch,
            u.margin,
            p.force_at_first_trip
                .map_or("never".to_owned(), |f| format!("{f:.2}")),
            p.time_to_first_trip
                .map_or("-".to_owned(), |t| format!("{:.0}", t * 1e3)),
        );
        out.insert(label.to_owned(), json!({ "unforced": u, "push": p }));
    }
    Ok(Value::Object(out))
}
