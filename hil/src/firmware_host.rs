//! The firmware's own C, compiled for the host (hil/build.rs): the joint loop of `control.c` and
//! the protocol handling of `board.c`, so tests run the very code the board runs.
//!
//! `board.c` keeps its state in one static, as the firmware does: [`HostBoard`] holds a global
//! lock for as long as it lives, so tests that use it run one at a time.
#![allow(unsafe_code)]

use std::sync::{Mutex, MutexGuard};

/// `dc_params` of control.h.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DcParams {
    pub pwm_max: u16,
    pub dead_band: u16,
    pub kp_q8: [u16; 3],
    pub ki_q16: [u16; 3],
    pub kd_q8: [u16; 3],
    pub derivative_alpha_q16: u16,
    pub current_alpha_q16: u16,
    pub limiter_gain_q12: u16,
    pub margin_q4: u16,
    pub overcurrent_q4: u16,
    pub adc_zero_q4: [u16; 3],
    pub compliance: u8,
    pub as_printed: u8,
}

/// `dc_setpoint` of control.h.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DcSetpoint {
    pub target: i32,
    pub ff: i16,
    pub ie: i16,
    pub limit: u8,
}

/// `dc_joint` of control.h: one joint's loop state.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DcJoint {
    pub acc: i32,
    pub n_prev: i32,
    pub e_prev: i16,
    pub v: i16,
    pub i_f: i16,
    pub e_sum: i16,
    pub flags: u8,
}

/// `DC_LIMITING` of control.h.
pub const DC_LIMITING: u8 = 0x04;
/// `DC_FF_FULL` of control.h: all of the feedforward, Q16.
pub const DC_FF_FULL: u32 = 65536;
/// `DC_FF_RAMP_STEP_1KHZ` of control.h.
pub const DC_FF_RAMP_STEP_1KHZ: u16 = 328;

/// `dc_ramp`: the soft start's next share of the feedforward.
pub fn ramp(ff_scale: u32, step: u16) -> u32 {
    // SAFETY: a pure function of its arguments.
    unsafe { ffi::dc_ramp(ff_scale, step) }
}

/// `board_inputs` of board.h.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BoardInputs {
    pub counts: [i32; 3],
    pub adc: [u16; 3],
    pub adc_valid: u8,
    pub encoder_errors: u8,
    pub rx_overrun: u8,
    pub loop_overrun: u8,
}

/// `board_identity` of board.h.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BoardIdentity {
    pub board_id: u32,
    pub capabilities: u16,
    pub reset_cause: u8,
}

mod ffi {
    use super::{BoardIdentity, BoardInputs, DcJoint, DcParams, DcSetpoint};

    unsafe extern "C" {
        pub fn dc_reset(s: *mut DcJoint);
        pub fn dc_adopt(s: *mut DcJoint, pwm: i16);
        pub fn dc_current(s: *mut DcJoint, p: *const DcParams, joint: u8, adc: u16) -> u8;
        pub fn dc_pid(
            s: *mut DcJoint,
            p: *const DcParams,
            joint: u8,
            n: i32,
            sp: *const DcSetpoint,
            ff_scale: u32,
        ) -> i16;
        pub fn dc_ramp(ff_scale: u32, step: u16) -> u32;

        pub fn board_init(id: *const BoardIdentity);
        pub fn host_tick(input: *const BoardInputs, pwm_out: *mut i16) -> u8;
        pub fn board_rx(byte: u8);
        pub fn board_rx_frame(encoded: *mut u8, len: u8);
        pub fn board_rx_dropped(frames: u8);
        pub fn board_service();
        pub fn board_mode() -> u8;
        pub fn board_faults() -> u16;
        pub fn board_status() -> u16;

        pub fn host_take_output(dst: *mut u8, cap: usize) -> usize;
        pub fn host_set_time_us(t: u32);
        pub fn host_set_counts(counts: *mut i32) -> u8;
        pub fn host_pwm_off_calls() -> u32;

        pub fn host_sizeof_dc_params() -> usize;
        pub fn host_sizeof_dc_joint() -> usize;
        pub fn host_sizeof_dc_setpoint() -> usize;
        pub fn host_sizeof_board_inputs() -> usize;
        pub fn host_sizeof_board_identity() -> usize;
    }
}

/// Whether the Rust mirrors above have the C structs' sizes (a field added on one side only
/// shows here first).
pub fn layouts_match() -> bool {
    // SAFETY: the size functions take nothing and touch nothing.
    unsafe {
        ffi::host_sizeof_dc_params() == size_of::<DcParams>()
            && ffi::host_sizeof_dc_joint() == size_of::<DcJoint>()
            && ffi::host_sizeof_dc_setpoint() == size_of::<DcSetpoint>()
            && ffi::host_sizeof_board_inputs() == size_of::<BoardInputs>()
            && ffi::host_sizeof_board_identity() == size_of::<BoardIdentity>()
    }
}

/// One joint of `control.c`: its state, and the functions of control.h on it.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CJoint {
    /// The state control.c keeps.
    pub state: DcJoint,
}

impl CJoint {
    /// A joint after `dc_reset`.
    pub fn new() -> Self {
        let mut j = Self::default();
        j.reset();
        j
    }

    /// `dc_reset`.
    pub fn reset(&mut self) {
        // SAFETY: `state` is a valid dc_joint for the call.
        unsafe { ffi::dc_reset(&mut self.state) }
    }

    /// `dc_adopt`.
    pub fn adopt(&mut self, pwm: i16) {
        // SAFETY: as above.
        unsafe { ffi::dc_adopt(&mut self.state, pwm) }
    }

    /// `dc_current`: true when the filtered current is beyond `overcurrent_q4`.
    pub fn current(&mut self, params: &DcParams, joint: u8, adc: u16) -> bool {
        // SAFETY: valid pointers for the call; control.c indexes the per-joint arrays by `joint`,
        // which must be below 3.
        assert!(joint < 3, "joint {joint}");
        unsafe { ffi::dc_current(&mut self.state, params, joint, adc) != 0 }
    }

    /// `dc_pid` with the whole feedforward: the PWM for this tick.
    pub fn pid(&mut self, params: &DcParams, joint: u8, count: i32, sp: &DcSetpoint) -> i16 {
        self.pid_scaled(params, joint, count, sp, DC_FF_FULL)
    }

    /// `dc_pid` with the share `ff_scale` (Q16) of the feedforward.
    pub fn pid_scaled(
        &mut self,
        params: &DcParams,
        joint: u8,
        count: i32,
        sp: &DcSetpoint,
        ff_scale: u32,
    ) -> i16 {
        assert!(joint < 3, "joint {joint}");
        // SAFETY: as above.
        unsafe { ffi::dc_pid(&mut self.state, params, joint, count, sp, ff_scale) }
    }

    /// Whether the current limit paused the PID on the last tick.
    pub fn limiting(&self) -> bool {
        self.state.flags & DC_LIMITING != 0
    }
}

static BOARD: Mutex<()> = Mutex::new(());

/// The board of `board.c`, with its platform functions from `csrc/host_port.c`.
pub struct HostBoard {
    _guard: MutexGuard<'static, ()>,
}

impl HostBoard {
    /// A freshly booted board (waits for any other test's board to be dropped).
    pub fn boot(id: BoardIdentity) -> Self {
        let guard = BOARD
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        // SAFETY: the lock makes this the only user of board.c's static state.
        unsafe {
            ffi::board_init(&id);
            let mut sink = [0u8; 256];
            while ffi::host_take_output(sink.as_mut_ptr(), sink.len()) > 0 {}
            let mut counts = [0i32; 3];
            ffi::host_set_counts(counts.as_mut_ptr());
            ffi::host_set_time_us(0);
        }
        Self { _guard: guard }
    }

    /// Feeds bytes from the PC, one by one.
    pub fn receive(&mut self, bytes: &[u8]) {
        for &b in bytes {
            // SAFETY: guarded, see `boot`.
            unsafe { ffi::board_rx(b) }
        }
    }

    /// One whole frame as the firmware's UART interrupt hands it over: COBS-encoded, without
    /// its delimiter (at most 255 bytes).
    pub fn receive_frame(&mut self, encoded: &[u8]) {
        let mut buf = encoded.to_vec();
        let len = u8::try_from(buf.len()).expect("a frame of at most 255 bytes");
        // SAFETY: guarded; board.c decodes `len` bytes of `buf` in place.
        unsafe { ffi::board_rx_frame(buf.as_mut_ptr(), len) }
    }

    /// Frames the UART interrupt discarded as oversize.
    pub fn dropped(&mut self, frames: u8) {
        // SAFETY: guarded.
        unsafe { ffi::board_rx_dropped(frames) }
    }

    /// One tick; returns the PWM.
    pub fn tick(&mut self, inputs: &BoardInputs) -> [i16; 3] {
        self.tick_led(inputs).0
    }

    /// One tick; returns the PWM and whether the status LED is lit.
    pub fn tick_led(&mut self, inputs: &BoardInputs) -> ([i16; 3], bool) {
        let mut pwm = [0i16; 3];
        // SAFETY: guarded; `pwm` has the three elements host_tick writes.
        let led = unsafe { ffi::host_tick(inputs, pwm.as_mut_ptr()) };
        (pwm, led != 0)
    }

    /// Runs the main loop's sending step.
    pub fn service(&mut self) {
        // SAFETY: guarded.
        unsafe { ffi::board_service() }
    }

    /// Everything the board has written to its UART since the last call.
    pub fn take_output(&mut self) -> Vec<u8> {
        let mut out = Vec::new();
        let mut buf = [0u8; 512];
        loop {
            // SAFETY: guarded; the buffer is as long as we say.
            let n = unsafe { ffi::host_take_output(buf.as_mut_ptr(), buf.len()) };
            if n == 0 {
                return out;
            }
            out.extend_from_slice(&buf[..n]);
        }
    }

    /// Sets the clock `board_port_time_us` reads.
    pub fn set_time_us(&mut self, t: u32) {
        // SAFETY: guarded.
        unsafe { ffi::host_set_time_us(t) }
    }

    /// The counts and mask of the SetEncoders applied since the last call.
    pub fn take_set_counts(&mut self) -> ([i32; 3], u8) {
        let mut counts = [0i32; 3];
        // SAFETY: guarded; three elements.
        let mask = unsafe { ffi::host_set_counts(counts.as_mut_ptr()) };
        (counts, mask)
    }

    /// How often EStop zeroed the outputs at once.
    pub fn pwm_off_calls(&self) -> u32 {
        // SAFETY: guarded.
        unsafe { ffi::host_pwm_off_calls() }
    }

    /// Mode, faults and status as the board holds them.
    pub fn mode(&self) -> u8 {
        // SAFETY: guarded.
        unsafe { ffi::board_mode() }
    }

    /// Latched faults.
    pub fn faults(&self) -> u16 {
        // SAFETY: guarded.
        unsafe { ffi::board_faults() }
    }

    /// Status bits of the last tick.
    pub fn status(&self) -> u16 {
        // SAFETY: guarded.
        unsafe { ffi::board_status() }
    }
}
