//! A simulated AVR, through the C shim of `csrc/shim.c` (simavr's own structs stay on the C side).
#![allow(unsafe_code)]

use std::ffi::{CStr, CString, c_char};
use std::path::Path;
use std::ptr::NonNull;

/// What went wrong with the simulated chip.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum AvrError {
    /// The ELF could not be loaded or the MCU made.
    #[error("cannot start the simulated {mcu}: {message}")]
    Load { mcu: &'static str, message: String },
    /// The firmware stopped (sleeping with interrupts off, or an invalid instruction).
    #[error("the firmware stopped at cycle {cycle} ({how})")]
    Stopped { cycle: u64, how: &'static str },
    /// A request the shim refused.
    #[error("simavr refused: {what}")]
    Refused { what: String },
}

/// The state of one I/O port.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Port {
    /// PORTx: the output latch (pull-ups for inputs).
    pub out: u8,
    /// DDRx: 1 = output.
    pub ddr: u8,
    /// PINx: the pin levels.
    pub pin: u8,
}

/// The timing of one interrupt vector, in cycles.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct IsrStats {
    /// Completed runs.
    pub count: u64,
    /// Longest entry-to-RETI, nested interrupts included.
    pub max_inclusive: u64,
    /// Longest entry-to-RETI, nested interrupts excluded: the handler's own cycles.
    pub max_own: u64,
    /// Longest from the interrupt flag being raised to RETI: latency, nesting and body.
    pub max_response: u64,
    /// Sum of the handler's own cycles over all runs.
    pub total_own: u64,
    /// Longest from the interrupt flag being raised to the handler's entry: how long it waited
    /// (for an instruction to finish, a section with interrupts off, other handlers).
    pub max_latency: u64,
}

#[repr(C)]
struct HilAvr {
    _opaque: [u8; 0],
}

unsafe extern "C" {
    fn hil_avr_new(
        elf: *const c_char,
        mcu: *const c_char,
        frequency: u32,
        err: *mut c_char,
        err_len: usize,
    ) -> *mut HilAvr;
    fn hil_avr_free(h: *mut HilAvr);
    fn hil_avr_run_until(h: *mut HilAvr, cycle: u64) -> i32;
    fn hil_avr_cycle(h: *const HilAvr) -> u64;
    fn hil_avr_pin_in(h: *mut HilAvr, port: c_char, pin: u8, level: u8);
    fn hil_avr_port(h: *mut HilAvr, port: c_char, out: *mut u8, ddr: *mut u8, pin: *mut u8) -> i32;
    fn hil_avr_data(h: *const HilAvr, addr: u16) -> u8;
    fn hil_avr_adc_mv(h: *mut HilAvr, channel: u8, millivolts: u32);
    fn hil_avr_uart_in(h: *mut HilAvr, byte: u8) -> i32;
    fn hil_avr_uart_out(h: *mut HilAvr, buf: *mut u8, cap: usize) -> usize;
    fn hil_avr_eeprom_write(h: *mut HilAvr, offset: u16, bytes: *const u8, len: u32) -> i32;
    fn hil_avr_watch_isr(h: *mut HilAvr, vector: u8) -> i32;
    fn hil_avr_level_vector(h: *mut HilAvr, vector: u8) -> i32;
    fn hil_avr_isr_stats(h: *const HilAvr, vector: u8, out: *mut IsrStats) -> i32;
    fn hil_avr_stack_peak(h: *const HilAvr) -> u32;
    fn hil_avr_uart_lost(h: *const HilAvr) -> u64;
    fn hil_avr_profile_start(h: *mut HilAvr) -> i32;
    fn hil_avr_slept(h: *const HilAvr) -> u64;
    fn hil_avr_max_cli(h: *const HilAvr, pc: *mut u32) -> u64;
    fn hil_avr_isr_histogram(h: *const HilAvr, vector: u8, out: *mut u32, n: usize) -> usize;
    fn hil_avr_profile_dump(h: *const HilAvr, path: *const c_char) -> i32;
}

/// Width of a bin of [`Avr::isr_histogram`], cycles.
pub const ISR_HISTOGRAM_WIDTH: u64 = 64;

/// One simulated chip running one firmware. Not `Send`: simavr is single-threaded.
pub struct Avr {
    h: NonNull<HilAvr>,
}

impl Avr {
    /// Loads `elf` into a simulated `mcu` clocked at `frequency` Hz, ready to run from reset.
    pub fn load(elf: &Path, mcu: &'static str, frequency: u32) -> Result<Self, AvrError> {
        let fail = |message: String| AvrError::Load { mcu, message };
        let path = CString::new(elf.as_os_str().as_encoded_bytes())
            .map_err(|_| fail(format!("{} holds a NUL byte", elf.display())))?;
        let name = CString::new(mcu).map_err(|_| fail("bad MCU name".into()))?;
        let mut err = [0 as c_char; 256];
        // SAFETY: the strings are NUL-terminated and outlive the call; `err` is as long as said.
        let h = unsafe {
            hil_avr_new(
                path.as_ptr(),
                name.as_ptr(),
                frequency,
                err.as_mut_ptr(),
                err.len(),
            )
        };
        NonNull::new(h).map(|h| Self { h }).ok_or_else(|| {
            // SAFETY: the shim wrote a NUL-terminated message into `err` (snprintf).
            let message = unsafe { CStr::from_ptr(err.as_ptr()) };
            fail(message.to_string_lossy().into_owned())
        })
    }

    /// Runs until the cycle counter reaches `cycle` (a sleeping chip skips to it).
    pub fn run_until(&mut self, cycle: u64) -> Result<(), AvrError> {
        // SAFETY: `h` is a live handle owned by self.
        match unsafe { hil_avr_run_until(self.h.as_ptr(), cycle) } {
            0 => Ok(()),
            code => Err(AvrError::Stopped {
                cycle: self.cycle(),
                how: if code == 1 {
                    "done: asleep with interrupts off"
                } else {
                    "crashed"
                },
            }),
        }
    }

    /// Cycles run since reset.
    pub fn cycle(&self) -> u64 {
        // SAFETY: live handle.
        unsafe { hil_avr_cycle(self.h.as_ptr()) }
    }

    /// Drives an input pin from outside (an encoder channel), `port` 'A'..='L'.
    pub fn set_pin(&mut self, port: char, pin: u8, level: bool) {
        // SAFETY: live handle; the shim ignores a port or pin simavr does not have.
        unsafe { hil_avr_pin_in(self.h.as_ptr(), port as c_char, pin, u8::from(level)) }
    }

    /// PORTx, DDRx and PINx of `port`.
    pub fn port(&mut self, port: char) -> Option<Port> {
        let mut p = Port::default();
        // SAFETY: live handle; the out-pointers are valid u8s.
        let rc = unsafe {
            hil_avr_port(
                self.h.as_ptr(),
                port as c_char,
                &mut p.out,
                &mut p.ddr,
                &mut p.pin,
            )
        };
        (rc == 0).then_some(p)
    }

    /// A byte of the data space (registers, I/O, RAM) at its data address.
    pub fn data(&self, addr: u16) -> u8 {
        // SAFETY: live handle; the shim bounds-checks the address.
        unsafe { hil_avr_data(self.h.as_ptr(), addr) }
    }

    /// A 16-bit register (low byte at `addr`).
    pub fn data16(&self, addr: u16) -> u16 {
        u16::from(self.data(addr)) | (u16::from(self.data(addr + 1)) << 8)
    }

    /// The voltage on ADC channel `channel`, mV.
    pub fn set_adc_millivolts(&mut self, channel: u8, millivolts: u32) {
        // SAFETY: live handle.
        unsafe { hil_avr_adc_mv(self.h.as_ptr(), channel, millivolts) }
    }

    /// One byte into UART0's receiver; false when its input FIFO is full (try again later: the
    /// FIFO drains at the baud rate, as a wire would).
    pub fn uart_push(&mut self, byte: u8) -> bool {
        // SAFETY: live handle.
        unsafe { hil_avr_uart_in(self.h.as_ptr(), byte) != 0 }
    }

    /// Appends what UART0 has sent since the last call.
    pub fn uart_take(&mut self, into: &mut Vec<u8>) {
        let mut buf = [0u8; 256];
        loop {
            // SAFETY: live handle; `buf` is as long as said.
            let n = unsafe { hil_avr_uart_out(self.h.as_ptr(), buf.as_mut_ptr(), buf.len()) };
            into.extend_from_slice(&buf[..n]);
            if n < buf.len() {
                return;
            }
        }
    }

    /// Bytes UART0 sent that the shim had no room for (0 unless nobody takes them).
    pub fn uart_lost(&self) -> u64 {
        // SAFETY: live handle.
        unsafe { hil_avr_uart_lost(self.h.as_ptr()) }
    }

    /// Writes the EEPROM (before the firmware reads it at boot).
    pub fn write_eeprom(&mut self, offset: u16, bytes: &[u8]) -> Result<(), AvrError> {
        let len = u32::try_from(bytes.len()).map_err(|_| AvrError::Refused {
            what: "EEPROM write too long".into(),
        })?;
        // SAFETY: live handle; simavr copies `len` bytes from `bytes`.
        let rc = unsafe { hil_avr_eeprom_write(self.h.as_ptr(), offset, bytes.as_ptr(), len) };
        if rc == 0 {
            Ok(())
        } else {
            Err(AvrError::Refused {
                what: format!("EEPROM write of {len} bytes at {offset}"),
            })
        }
    }

    /// Starts timing interrupt `vector` (up to ten).
    pub fn watch_isr(&mut self, vector: u8) -> Result<(), AvrError> {
        // SAFETY: live handle.
        if unsafe { hil_avr_watch_isr(self.h.as_ptr(), vector) } == 0 {
            Ok(())
        } else {
            Err(AvrError::Refused {
                what: format!("timing vector {vector}"),
            })
        }
    }

    /// Serves `vector` as the chip does: requested while its flag and its enable bit are both
    /// set, so that a flag that rose while the firmware had the vector masked is served once it
    /// unmasks it (simavr 1.6 drops it: it queues an interrupt only if it is enabled when its
    /// flag rises).
    pub fn serve_as_level(&mut self, vector: u8) -> Result<(), AvrError> {
        // SAFETY: live handle.
        if unsafe { hil_avr_level_vector(self.h.as_ptr(), vector) } == 0 {
            Ok(())
        } else {
            Err(AvrError::Refused {
                what: format!("serving vector {vector} by flag and enable"),
            })
        }
    }

    /// The timing of a watched vector.
    pub fn isr_stats(&self, vector: u8) -> Option<IsrStats> {
        let mut s = IsrStats::default();
        // SAFETY: live handle; `s` has the C struct's layout (six u64).
        (unsafe { hil_avr_isr_stats(self.h.as_ptr(), vector, &mut s) } == 0).then_some(s)
    }

    /// How many runs of a watched vector took 0-63 own cycles, 64-127, …, each bin
    /// [`ISR_HISTOGRAM_WIDTH`] wide; the last bin holds everything beyond.
    pub fn isr_histogram(&self, vector: u8) -> Vec<u32> {
        let mut bins = vec![0u32; 256];
        // SAFETY: live handle; `bins` holds as many u32 as said.
        let n = unsafe {
            hil_avr_isr_histogram(self.h.as_ptr(), vector, bins.as_mut_ptr(), bins.len())
        };
        bins.truncate(n);
        bins
    }

    /// The main loop's longest stretch with interrupts off (global flag clear, no handler
    /// running), cycles, and the byte address in flash where it began.
    pub fn max_main_cli(&self) -> (u64, u32) {
        let mut pc = 0u32;
        // SAFETY: live handle; `pc` is a valid u32 to write.
        let cycles = unsafe { hil_avr_max_cli(self.h.as_ptr(), &mut pc) };
        (cycles, pc)
    }

    /// Cycles the core has spent asleep (in the main loop's SLEEP, waiting for an interrupt).
    pub fn slept(&self) -> u64 {
        // SAFETY: live handle.
        unsafe { hil_avr_slept(self.h.as_ptr()) }
    }

    /// The deepest the stack has reached below the top of RAM, bytes (from RAM painted at load).
    pub fn stack_peak(&self) -> u32 {
        // SAFETY: live handle.
        unsafe { hil_avr_stack_peak(self.h.as_ptr()) }
    }
}

impl Avr {
    /// Development aid: counts the cycles spent at each instruction from now on (one instruction
    /// per simavr step: slower).
    pub fn profile_start(&mut self) -> Result<(), AvrError> {
        // SAFETY: live handle.
        if unsafe { hil_avr_profile_start(self.h.as_ptr()) } == 0 {
            Ok(())
        } else {
            Err(AvrError::Refused {
                what: "profiling".into(),
            })
        }
    }

    /// Writes the profile: one `byte_address cycles` line (hex, decimal) per instruction run.
    pub fn profile_dump(&self, path: &Path) -> Result<(), AvrError> {
        let refused = || AvrError::Refused {
            what: format!("writing the profile to {}", path.display()),
        };
        let c = CString::new(path.as_os_str().as_encoded_bytes()).map_err(|_| refused())?;
        // SAFETY: live handle; NUL-terminated path.
        if unsafe { hil_avr_profile_dump(self.h.as_ptr(), c.as_ptr()) } == 0 {
            Ok(())
        } else {
            Err(refused())
        }
    }
}

impl Drop for Avr {
    fn drop(&mut self) {
        // SAFETY: the handle is ours and freed once.
        unsafe { hil_avr_free(self.h.as_ptr()) }
    }
}
