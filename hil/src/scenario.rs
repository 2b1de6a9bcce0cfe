//! `delta-hil --workout`: the harness drives its own firmware with an in-process PC (no pty, no
//! server): handshake, calibration-free start-up, homing in `Pwm`, then the joint loop at 500 Hz
//! of setpoints through holds, a push that makes the current limit act, steps that saturate the
//! PWM and one-count steps inside the dead band, over and over; then the drop: held at the top of
//! the stroke, e-stopped, re-armed 20 ms into the fall (a `Config` arriving as the encoders turn
//! fastest, as the server's Reset sends it), held at the top again, e-stopped and left to fall
//! onto the stops. It exists to measure what needs the loop busy: the 1 kHz tick's worst case with
//! every path taken and telemetry going out, the stack's depth, the encoder interrupts' latency
//! against the edges' spacing, and the harness's speed; and to check, at rest after the drop, that
//! the firmware counted every edge the harness drove.

use std::collections::VecDeque;
use std::time::Instant;

use anyhow::{Context, bail};
use delta_core::link::{
    ClearFaults, FaultBits, Frame, Hello, Message, Mode, Pwm, SetEncoders, StatusBits, Telemetry,
};
use delta_core::robot::RobotDescription;

use crate::avr::IsrStats;
use crate::board_map;
use crate::pc::{self, Client, Units};
use crate::rig::EncoderTiming;
use crate::rig::Rig;

/// Telemetry (and setpoints) every second tick: 500 Hz, what SERIAL.md section 13 gives 1 Mbaud.
pub const DIVISOR: u16 = 2;

/// What a workout saw.
#[derive(Debug, Clone, Default)]
pub struct Report {
    /// Simulated time, s.
    pub sim_seconds: f64,
    /// Wall time, s.
    pub wall_seconds: f64,
    /// The 1 kHz tick's timing.
    pub tick: IsrStats,
    /// The UART receive interrupt's timing.
    pub uart_rx: IsrStats,
    /// Encoder 0's channel-A interrupt's timing.
    pub encoder: IsrStats,
    /// The ADC interrupt's timing.
    pub adc: IsrStats,
    /// The tick's runs by own cycles (bins of 64 cycles).
    pub tick_histogram: Vec<u32>,
    /// Deepest stack, bytes.
    pub stack_peak: u32,
    /// Share of the CPU's cycles spent awake during the workout (the rest it slept).
    pub cpu_busy: f64,
    /// Telemetry frames received.
    pub telemetry: u64,
    /// Setpoints sent.
    pub setpoints: u64,
    /// Ticks (in telemetry) with each joint's current limit acting.
    pub limit_ticks: [u64; 3],
    /// Ticks (in telemetry) with each joint's PWM saturated.
    pub saturated_ticks: [u64; 3],
    /// Faults seen latched from power-on (its `RESET` and the drop's own `ESTOP` left out).
    pub faults: FaultBits,
    /// At rest after the drop, the firmware's counts less the counts the harness's pins show
    /// (less where they stood when homing set the firmware's to zero): a lost edge shows here.
    pub count_error: [i32; 3],
    /// The encoder edges' closest spacing and the encoder interrupts' worst latency.
    pub encoders: EncoderTiming,
    /// The main loop's longest stretch with interrupts off, cycles, and where (flash byte
    /// address).
    pub main_interrupts_off: (u64, u32),
    /// Frames the PC could not decode.
    pub bad_frames: u64,
}

struct Pc {
    rig: Rig,
    client: Client,
    to_board: VecDeque<u8>,
    out: Vec<u8>,
    inbox: VecDeque<Frame>,
    bad_frames: u64,
    /// Faults in every telemetry and `Fault` frame since this was last cleared.
    faults_seen: FaultBits,
}

impl Pc {
    fn send(&mut self, message: Message) {
        let bytes = self.client.frame(&message);
        self.to_board.extend(bytes);
    }

    /// One substep of the rig, moving bytes both ways.
    fn step(&mut self) -> anyhow::Result<()> {
        while let Some(&b) = self.to_board.front() {
            if !self.rig.avr().uart_push(b) {
                break;
            }
            self.to_board.pop_front();
        }
        self.rig.step()?;
        self.out.clear();
        self.rig.avr().uart_take(&mut self.out);
        let out = std::mem::take(&mut self.out);
        for frame in self.client.decode(&out) {
            match frame {
                Ok(f) => {
                    match &f.message {
                        Message::Telemetry(t) => self.faults_seen |= t.faults,
                        Message::Fault(r) => self.faults_seen |= r.raised,
                        _ => {}
                    }
                    self.inbox.push_back(f);
                }
                Err(_) => self.bad_frames += 1,
            }
        }
        self.out = out;
        Ok(())
    }

    /// Runs until a frame `want` accepts arrives (others are dropped), within `ms` of sim time.
    fn expect(
        &mut self,
        what: &str,
        ms: u32,
        mut want: impl FnMut(&Message) -> bool,
    ) -> anyhow::Result<Frame> {
        for _ in 0..ms * 10 {
            self.step()?;
            while let Some(f) = self.inbox.pop_front() {
                if want(&f.message) {
                    return Ok(f);
                }
            }
        }
        bail!("no {what} from the firmware within {ms} ms")
    }

    fn command(&mut self, message: Message) -> anyhow::Result<()> {
        let seq = self.client.next_seq();
        let name = message.message_type().name();
        self.send(message);
        let f = self.expect(name, 100, |m| {
            matches!(m, Message::Ack(a) if a.seq == seq)
                || matches!(m, Message::Nack(n) if n.seq == seq)
        })?;
        match f.message {
            Message::Ack(_) => Ok(()),
            other => bail!("{name} refused: {other:?}"),
        }
    }

    /// Runs for `seconds` of simulated time; in `JointPid` (`target` given), answers each
    /// telemetry with a setpoint for `target`. Returns the last telemetry.
    fn hold(
        &mut self,
        units: &Units,
        pwm_max: u16,
        target: Option<[f64; 3]>,
        seconds: f64,
    ) -> anyhow::Result<Option<Telemetry>> {
        let until = self.rig.time() + seconds;
        let mut last = None;
        while self.rig.time() < until {
            self.step()?;
            while let Some(f) = self.inbox.pop_front() {
                if let Message::Telemetry(t) = f.message {
                    if let Some(target) = &target {
                        let measured = t.counts.map(|c| units.angle(c));
                        self.send(Message::Setpoint(pc::setpoint(
                            units, pwm_max, target, &measured, true,
                        )));
                    }
                    last = Some(t);
                }
            }
        }
        Ok(last)
    }
}

/// Runs the workout for `seconds` of simulated time.
pub fn workout(
    elf: &std::path::Path,
    robot: &RobotDescription,
    seconds: f64,
) -> anyhow::Result<Report> {
    let rig = Rig::new(elf, robot).with_context(|| format!("loading {}", elf.display()))?;
    let mut pc = Pc {
        rig,
        client: Client::new(),
        to_board: VecDeque::new(),
        out: Vec::new(),
        inbox: VecDeque::new(),
        bad_frames: 0,
        faults_seen: FaultBits::EMPTY,
    };
    let started = Instant::now();
    let units = Units::new(robot);
    let pwm_max = robot.electronics.pwm_max;

    // Bytes sent before the firmware has enabled its receiver are lost, as on a board: the PC
    // says hello every 100 ms until answered (section 10).
    let mut answered = false;
    for _ in 0..30 {
        pc.to_board.push_back(0x00);
        pc.send(Message::Hello(Hello { nonce: 0x5EED }));
        if pc
            .expect(
                "HelloReply",
                100,
                |m| matches!(m, Message::HelloReply(r) if r.nonce == 0x5EED),
            )
            .is_ok()
        {
            answered = true;
            break;
        }
    }
    if !answered {
        bail!("the firmware did not answer Hello within 3 s");
    }
    pc.command(Message::Config(pc::config(robot, Mode::Idle, DIVISOR)?))?;
    pc.command(Message::ClearFaults(ClearFaults {
        mask: FaultBits::ALL,
    }))?;
    // Homing as the serial driver does it: a low PWM towards the lower stops, then the counts set.
    pc.command(Message::Config(pc::config(robot, Mode::Pwm, DIVISOR)?))?;
    for _ in 0..100 {
        pc.send(Message::Pwm(Pwm { pwm: [-20; 3] }));
        for _ in 0..20 {
            pc.step()?;
        }
    }
    // At rest on the stops before the counts are set (100 ms, the watchdog fed), so that the
    // pins' count then is the firmware's zero.
    for _ in 0..5 {
        pc.send(Message::Pwm(Pwm { pwm: [0; 3] }));
        for _ in 0..200 {
            pc.step()?;
        }
    }
    let homed_at = pc.rig.shown_counts();
    pc.command(Message::SetEncoders(SetEncoders {
        counts: [0; 3],
        mask: 0b111,
    }))?;
    pc.command(Message::Config(pc::config(robot, Mode::JointPid, DIVISOR)?))?;
    pc.inbox.clear();
    // Power-on's RESET is expected (and cleared above); any other fault of the start-up counts.
    pc.faults_seen = FaultBits(pc.faults_seen.bits() & !FaultBits::RESET.bits());
    let profile = std::env::var_os("DELTA_HIL_PROFILE");
    if profile.is_some() {
        pc.rig.avr().profile_start()?;
    }

    let mut report = Report::default();
    let (cycle0, slept0) = (pc.rig.avr_ref().cycle(), pc.rig.avr_ref().slept());
    let low = robot.geometry.joint_range[0];
    let high = robot.geometry.joint_range[1];
    let mid = 0.5 * (low + high);
    let t0 = pc.rig.time();
    let mut last: Option<Telemetry> = None;
    while pc.rig.time() - t0 < seconds {
        pc.step()?;
        while let Some(f) = pc.inbox.pop_front() {
            let Message::Telemetry(t) = f.message else {
                continue;
            };
            report.telemetry += 1;
            for j in 0..3 {
                report.limit_ticks[j] += u64::from(t.status.contains(StatusBits::limit(j)));
                report.saturated_ticks[j] += u64::from(t.status.contains(StatusBits::saturated(j)));
            }
            last = Some(t);
            // One setpoint per telemetry, as the server streams them.
            // Phases of 3 s: hold mid-stroke; a 5 N push down that the current limit yields to;
            // steps to the ends of the stroke; a 12 N push held stiffly (limit off: the PWM
            // saturates); one-count steps around mid-stroke (eq. 12's dead band).
            let phase = (pc.rig.time() - t0) % 3.0;
            let (target, push, limit) = if phase < 0.7 {
                ([mid; 3], [0.0; 3], true)
            } else if phase < 1.4 {
                ([mid; 3], [0.0, 0.0, -5.0], true)
            } else if phase < 1.9 {
                ([high, low, mid], [0.0; 3], true)
            } else if phase < 2.5 {
                ([high; 3], [0.0, 0.0, -12.0], false)
            } else {
                let wiggle = if ((phase * 50.0) as u32).is_multiple_of(2) {
                    1
                } else {
                    -1
                };
                let step = f64::from(wiggle) / units.counts_per_radian;
                ([mid + step; 3], [0.0; 3], true)
            };
            pc.rig.push(push);
            let measured = t.counts.map(|c| units.angle(c));
            pc.send(Message::Setpoint(pc::setpoint(
                &units, pwm_max, &target, &measured, limit,
            )));
            report.setpoints += 1;
        }
    }
    if last.is_none() {
        bail!("no telemetry during the workout");
    }

    // The drop (see the module's documentation), no hand on the platform.
    pc.rig.push([0.0; 3]);
    let top = Some([high; 3]);
    pc.hold(&units, pwm_max, top, 0.4)?;
    pc.command(Message::EStop)?;
    // 20 ms into the fall from the top (the fall's fastest is at 25 ms, 22 counts/ms, just
    // before the stops; a `ClearFaults` and the `Config` follow in the next 2 ms).
    pc.hold(&units, pwm_max, None, 0.020)?;
    pc.command(Message::ClearFaults(ClearFaults {
        mask: FaultBits::ALL,
    }))?;
    pc.command(Message::Config(pc::config(robot, Mode::JointPid, DIVISOR)?))?;
    pc.hold(&units, pwm_max, top, 0.4)?;
    pc.command(Message::EStop)?;
    let rest = pc
        .hold(&units, pwm_max, None, 0.5)?
        .context("no telemetry after the drop")?;
    let shown = pc.rig.shown_counts();
    report.count_error = [0, 1, 2].map(|j| rest.counts[j] - (shown[j] - homed_at[j]));
    report.faults = FaultBits(pc.faults_seen.bits() & !FaultBits::ESTOP.bits());
    report.encoders = pc.rig.encoder_timing();
    report.main_interrupts_off = pc.rig.avr_ref().max_main_cli();

    let avr = pc.rig.avr_ref();
    if let Some(path) = profile {
        avr.profile_dump(std::path::Path::new(&path))?;
    }
    report.sim_seconds = pc.rig.time();
    report.wall_seconds = started.elapsed().as_secs_f64();
    report.tick = avr.isr_stats(board_map::vector::TICK).unwrap_or_default();
    report.uart_rx = avr
        .isr_stats(board_map::vector::USART0_RX)
        .unwrap_or_default();
    report.encoder = avr.isr_stats(board_map::vector::INT4).unwrap_or_default();
    report.adc = avr.isr_stats(board_map::vector::ADC).unwrap_or_default();
    report.stack_peak = avr.stack_peak();
    let cycles = (avr.cycle() - cycle0) as f64;
    report.cpu_busy = 1.0 - (avr.slept() - slept0) as f64 / cycles.max(1.0);
    report.tick_histogram = avr.isr_histogram(board_map::vector::TICK);
    report.bad_frames = pc.bad_frames;
    Ok(report)
}

impl Report {
    /// The report as a Markdown table.
    pub fn table(&self) -> String {
        let period = 16_000.0;
        let row = |name: &str, s: &IsrStats| {
            format!(
                "| {name} | {} | {} | {} ({:.1}%) | {} ({:.1}%) | {:.0} |\n",
                s.count,
                s.max_own,
                s.max_inclusive,
                100.0 * s.max_inclusive as f64 / period,
                s.max_response,
                100.0 * s.max_response as f64 / period,
                if s.count > 0 {
                    s.total_own as f64 / s.count as f64
                } else {
                    0.0
                },
            )
        };
        let mut t = format!(
            "workout: {:.2} s simulated in {:.2} s wall ({:.2}x real time), {} telemetry, {} \
             setpoints, {} bad frames, stack peak {} B, CPU awake {:.1}% of its cycles\n\
             limit ticks {:?}, saturated ticks {:?}, faults {:?}\n\
             after the drop: count error {:?}; encoder edges at least {} cycles apart, their \
             interrupts waited at most {} cycles (flag to RETI {}), most counts in a substep {}; \
             main loop's interrupts off at most {} cycles (at {:#x})\n\n\
             | interrupt | runs | max own cycles | max with nesting (of 1 ms) | max from flag to RETI (of 1 ms) | mean own |\n\
             |---|---:|---:|---:|---:|---:|\n",
            self.sim_seconds,
            self.wall_seconds,
            self.sim_seconds / self.wall_seconds.max(1e-9),
            self.telemetry,
            self.setpoints,
            self.bad_frames,
            self.stack_peak,
            100.0 * self.cpu_busy,
            self.limit_ticks,
            self.saturated_ticks,
            self.faults.names().collect::<Vec<_>>(),
            self.count_error,
            self.encoders.min_edge_gap.unwrap_or(0),
            self.encoders.max_latency,
            self.encoders.max_response,
            self.encoders.max_substep_counts,
            self.main_interrupts_off.0,
            self.main_interrupts_off.1,
        );
        t.push_str(&row("1 kHz tick (TIMER3_COMPA)", &self.tick));
        t.push_str(&row("UART0 receive", &self.uart_rx));
        t.push_str(&row("encoder 0 A (INT4)", &self.encoder));
        t.push_str(&row("ADC", &self.adc));
        t.push_str("\n1 kHz tick, own cycles: runs\n");
        let w = crate::avr::ISR_HISTOGRAM_WIDTH;
        for (i, &n) in self.tick_histogram.iter().enumerate() {
            if n > 0 {
                t.push_str(&format!(
                    "  {:>5}..{:<5} {n}\n",
                    i as u64 * w,
                    (i as u64 + 1) * w
                ));
            }
        }
        t
    }
}
