//! The serial port's thread: it reads (1 ms timeout) and stamps what it read, writes the frames
//! the loop queued, and reopens the path every 100 ms once the port has failed or vanished.

use std::io::ErrorKind;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, SyncSender};
use std::time::{Duration, Instant};

use delta_core::host_link::Outgoing;

/// The port thread's read timeout: how long a frame to send may wait behind a read.
const READ_TIMEOUT: Duration = Duration::from_millis(1);
/// Between two attempts to reopen a vanished port.
const REOPEN_EVERY: Duration = Duration::from_millis(100);

/// What the port thread tells the loop.
pub(super) enum PortEvent {
    /// The port is open again after it was lost.
    Reopened,
    /// Bytes, and when they arrived (µs since the driver started).
    Bytes {
        buf: [u8; 256],
        len: usize,
        at_us: u64,
    },
    /// The port failed or vanished.
    Lost(String),
}

pub(super) fn open_port(
    path: &str,
    baud: u32,
) -> serialport::Result<Box<dyn serialport::SerialPort>> {
    serialport::new(path, baud).timeout(READ_TIMEOUT).open()
}

/// The port's thread: reads, writes, reopens.
pub(super) struct PortThread {
    pub(super) path: String,
    pub(super) baud: u32,
    pub(super) epoch: Instant,
    pub(super) events: SyncSender<PortEvent>,
    pub(super) frames: Receiver<Outgoing>,
    pub(super) stop: Arc<AtomicBool>,
}

impl PortThread {
    pub(super) fn run(self, first: Box<dyn serialport::SerialPort>) {
        // The loop's setpoints reach the board only through this thread: at normal priority a busy
        // machine left it unscheduled long enough for the board's 50 ms watchdog to stop the
        // coils (seen beside a cold build, on the emulator). It sleeps in its reads, so it cannot
        // hold a core.
        crate::realtime::ask_fifo("serial port thread", crate::realtime::PORT_PRIORITY);
        let mut port = Some(first);
        while !self.stop.load(Ordering::Relaxed) {
            match port.as_mut() {
                Some(p) => {
                    if let Err(reason) = self.serve(p.as_mut()) {
                        port = None;
                        if self.events.send(PortEvent::Lost(reason)).is_err() {
                            return;
                        }
                    }
                }
                None => match open_port(&self.path, self.baud) {
                    Ok(p) => {
                        // What was queued for the lost connection is not for the new one.
                        while self.frames.try_recv().is_ok() {}
                        port = Some(p);
                        if self.events.send(PortEvent::Reopened).is_err() {
                            return;
                        }
                    }
                    Err(_) => {
                        while self.frames.try_recv().is_ok() {}
                        std::thread::sleep(REOPEN_EVERY);
                    }
                },
            }
        }
    }

    /// One read (up to the timeout) and every frame queued; `Err` with why the port is gone.
    fn serve(&self, port: &mut dyn serialport::SerialPort) -> Result<(), String> {
        let mut buf = [0u8; 256];
        match port.read(&mut buf) {
            Ok(0) => return Err("the port closed".into()),
            Ok(len) => {
                let at_us = micros(self.epoch.elapsed());
                if self
                    .events
                    .send(PortEvent::Bytes { buf, len, at_us })
                    .is_err()
                {
                    return Ok(());
                }
            }
            Err(e) if matches!(e.kind(), ErrorKind::TimedOut | ErrorKind::Interrupted) => {}
            Err(e) => return Err(e.to_string()),
        }
        while let Ok(frame) = self.frames.try_recv() {
            port.write_all(frame.bytes()).map_err(|e| e.to_string())?;
        }
        Ok(())
    }
}

/// A duration in µs, the session's unit.
pub(super) fn micros(d: Duration) -> u64 {
    u64::try_from(d.as_micros()).unwrap_or(u64::MAX)
}
