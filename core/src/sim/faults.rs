//! The faults the simulator acts out ([`InjectedFault`]), each at the part where it happens: the
//! encoder's count and the current sensor's ADC count on their way out of [`super::SimDriver::read`],
//! the H-bridge's duty on its way into the plant, the spring and the coil inside the plant.

use crate::injection::{FaultFilter, InjectedFault};

/// The faults being acted out, and what each needs to remember.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Injections {
    active: Vec<Active>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Active {
    fault: InjectedFault,
    /// Simulated time at onset, s (a drift grows from here).
    since: f64,
    /// A frozen reading: the value the sensor last reported before it froze.
    frozen: Option<i32>,
}

impl Injections {
    /// The faults being acted out, oldest first.
    pub fn list(&self) -> Vec<InjectedFault> {
        self.active.iter().map(|a| a.fault).collect()
    }

    /// Whether any is.
    pub fn is_empty(&self) -> bool {
        self.active.is_empty()
    }

    /// Starts acting out `fault` at simulated time `now` (replacing one of the same kind on the
    /// same joint). `last_counts` and `last_current_counts` are what the sensors last reported:
    /// where a stuck one stays.
    pub fn inject(
        &mut self,
        fault: InjectedFault,
        now: f64,
        last_counts: &[i32; 3],
        last_current_counts: &[u16; 3],
    ) {
        let same = |a: &Active| a.fault.kind() == fault.kind() && a.fault.joint() == fault.joint();
        self.active.retain(|a| !same(a));
        let frozen = match fault {
            InjectedFault::EncoderStuck { joint } => last_counts.get(joint).copied(),
            InjectedFault::CurrentSensorStuck { joint } => {
                last_current_counts.get(joint).map(|&c| i32::from(c))
            }
            _ => None,
        };
        self.active.push(Active {
            fault,
            since: now,
            frozen,
        });
    }

    /// Stops acting out those `filter` matches; returns how many.
    pub fn clear(&mut self, filter: &FaultFilter) -> usize {
        let before = self.active.len();
        self.active.retain(|a| !filter.matches(&a.fault));
        before - self.active.len()
    }

    /// Whether the link is stalled.
    pub fn link_stalled(&self) -> bool {
        self.active
            .iter()
            .any(|a| a.fault == InjectedFault::LinkStall)
    }

    fn on(&self, joint: usize, pick: impl Fn(&InjectedFault) -> bool) -> bool {
        self.active
            .iter()
            .any(|a| a.fault.joint() == Some(joint) && pick(&a.fault))
    }

    /// Per joint: its spring broken.
    pub fn springs_broken(&self) -> [bool; 3] {
        [0, 1, 2].map(|j| self.on(j, |f| matches!(f, InjectedFault::SpringBroken { .. })))
    }

    /// Per joint: its coil open.
    pub fn coils_open(&self) -> [bool; 3] {
        [0, 1, 2].map(|j| self.on(j, |f| matches!(f, InjectedFault::CoilOpen { .. })))
    }

    /// The duty the H-bridges apply for the commanded `pwm`: a saturated one drives full duty in
    /// the commanded direction whenever it is commanded anything.
    pub fn bridge(&self, pwm: [i16; 3], pwm_max: i16) -> [i16; 3] {
        let mut out = pwm;
        for (j, d) in out.iter_mut().enumerate() {
            if *d != 0 && self.on(j, |f| matches!(f, InjectedFault::DriverSaturated { .. })) {
                *d = pwm_max * d.signum();
            }
        }
        out
    }

    /// The encoder counts as reported: frozen, or shifted by a jump.
    pub fn encoders(&self, counts: &mut [i32; 3]) {
        for a in &self.active {
            match a.fault {
                InjectedFault::EncoderStuck { joint } => {
                    if let (Some(c), Some(frozen)) = (counts.get_mut(joint), a.frozen) {
                        *c = frozen;
                    }
                }
                InjectedFault::EncoderJump { joint, counts: n } => {
                    if let Some(c) = counts.get_mut(joint) {
                        *c = c.saturating_add(n);
                    }
                }
                _ => {}
            }
        }
    }

    /// The extra current each sensor sees at simulated time `now`, A: a drift's offset.
    pub fn current_offsets(&self, now: f64) -> [f64; 3] {
        let mut offsets = [0.0; 3];
        for a in &self.active {
            if let InjectedFault::CurrentSensorDrift { joint, amps_per_s } = a.fault
                && let Some(o) = offsets.get_mut(joint)
            {
                *o += amps_per_s * (now - a.since).max(0.0);
            }
        }
        offsets
    }

    /// The ADC counts as reported: a stuck sensor's frozen.
    pub fn current_sensors(&self, counts: &mut [u16; 3]) {
        for a in &self.active {
            if let (InjectedFault::CurrentSensorStuck { joint }, Some(frozen)) = (a.fault, a.frozen)
                && let Some(c) = counts.get_mut(joint)
            {
                *c = u16::try_from(frozen).unwrap_or(*c);
            }
        }
    }
}
