//! The port a board without hardware offers (`delta-server emulate-board`, `delta-hil`): a
//! pseudo-terminal pair (`openpty`) in raw mode, and a symlink at a stable path to its slave side
//! that clients open as they would `/dev/ttyACM0`.
//!
//! Not simavr's `uart_pty` part: it always opens `/tmp/simavr-uart0`, so two boards (tests in
//! parallel) would take each other's port. Each board here opens a fresh pty and keeps the slave
//! open itself, so the port lives while clients come and go (a pty whose last slave closes reads
//! as hung up); closing both sides (`unplug`) makes the device vanish: `/dev/pts/N` disappears and
//! the symlink dangles, as a USB port does when its cable is pulled. A new pty (`replug`) gets the
//! symlink re-pointed in one step (a new link renamed over the old), so a client reopening the
//! path never finds it missing half-way.
//!
//! [`ClockedBoard`] runs a board model on such a pty for the serial driver's tests.

mod clocked;

pub use clocked::ClockedBoard;

use std::fs::File;
use std::io::{self, Read, Write};
use std::os::fd::{AsFd, AsRawFd, OwnedFd};
use std::path::{Path, PathBuf};

use nix::fcntl::{FcntlArg, OFlag, fcntl};
use nix::pty::openpty;
use nix::sys::termios::{SetArg, cfmakeraw, tcgetattr, tcsetattr};

/// One pseudo-terminal: the master side the board reads and writes, and the slave it holds.
pub struct Pty {
    master: File,
    _slave: OwnedFd,
    slave_path: PathBuf,
    dropped: u64,
}

impl Pty {
    /// Opens a new pty, its slave in raw mode (no echo of the board's bytes back into it, no line
    /// editing, every byte value passed), its master non-blocking.
    pub fn open() -> io::Result<Self> {
        let pair = openpty(None, None).map_err(io::Error::from)?;
        let mut termios = tcgetattr(pair.slave.as_fd()).map_err(io::Error::from)?;
        cfmakeraw(&mut termios);
        tcsetattr(pair.slave.as_fd(), SetArg::TCSANOW, &termios).map_err(io::Error::from)?;
        let flags = fcntl(pair.master.as_fd(), FcntlArg::F_GETFL).map_err(io::Error::from)?;
        let flags = OFlag::from_bits_truncate(flags) | OFlag::O_NONBLOCK;
        fcntl(pair.master.as_fd(), FcntlArg::F_SETFL(flags)).map_err(io::Error::from)?;
        let slave_path = std::fs::read_link(format!("/proc/self/fd/{}", pair.slave.as_raw_fd()))?;
        Ok(Self {
            master: File::from(pair.master),
            _slave: pair.slave,
            slave_path,
            dropped: 0,
        })
    }

    /// The slave's device path (`/dev/pts/N`).
    pub fn slave_path(&self) -> &Path {
        &self.slave_path
    }

    /// Reads what the client has written, at most `max` bytes, without waiting.
    pub fn read_into(&mut self, into: &mut Vec<u8>, max: usize) -> io::Result<()> {
        let mut buf = [0u8; 512];
        let mut left = max;
        while left > 0 {
            let want = left.min(buf.len());
            match self.master.read(&mut buf[..want]) {
                Ok(0) => return Ok(()),
                Ok(n) => {
                    into.extend_from_slice(&buf[..n]);
                    left -= n;
                }
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => return Ok(()),
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
        Ok(())
    }

    /// Bytes dropped because the client did not read them in time (a full pty buffer).
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Writes `bytes` toward the client without waiting; what does not fit (a client that does not
    /// read) is dropped, as bytes a UART sends into a full receiver are lost.
    pub fn write(&mut self, bytes: &[u8]) -> io::Result<()> {
        let mut rest = bytes;
        while !rest.is_empty() {
            match self.master.write(rest) {
                Ok(n) => rest = &rest[n..],
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => {
                    self.dropped += rest.len() as u64;
                    return Ok(());
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
        Ok(())
    }
}

/// The stable path clients open: a symlink re-pointed at each new pty.
pub struct Link {
    path: PathBuf,
    /// The temporary directory made for a default path, removed at the end.
    made_dir: Option<PathBuf>,
}

impl Link {
    /// The link at `path`, or `tty` in a fresh temporary directory named from `prefix` (e.g.
    /// `delta-board`) when none is given.
    pub fn new(path: Option<PathBuf>, prefix: &str) -> io::Result<Self> {
        match path {
            Some(path) => Ok(Self {
                path,
                made_dir: None,
            }),
            None => {
                let template = std::env::temp_dir().join(format!("{prefix}-XXXXXX"));
                let dir = nix::unistd::mkdtemp(&template).map_err(io::Error::from)?;
                Ok(Self {
                    path: dir.join("tty"),
                    made_dir: Some(dir),
                })
            }
        }
    }

    /// Where clients open the port.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Points the link at `target`, replacing what was there in one step (rename).
    pub fn point(&self, target: &Path) -> io::Result<()> {
        let name = self
            .path
            .file_name()
            .map_or_else(|| "tty".into(), |n| n.to_string_lossy().into_owned());
        let tmp = self
            .path
            .with_file_name(format!(".{name}.{}.new", std::process::id()));
        match std::fs::remove_file(&tmp) {
            Err(e) if e.kind() != io::ErrorKind::NotFound => return Err(e),
            _ => {}
        }
        std::os::unix::fs::symlink(target, &tmp)?;
        std::fs::rename(&tmp, &self.path)
    }

    /// Removes the link (and the directory made for it). Best effort: called on the way out.
    pub fn remove(&self) {
        let _ = std::fs::remove_file(&self.path);
        if let Some(dir) = &self.made_dir {
            let _ = std::fs::remove_dir(dir);
        }
    }
}

#[cfg(test)]
mod tests {
    use nix::poll::{PollFd, PollFlags, PollTimeout, poll};

    use super::*;

    /// Waits up to `ms` for bytes from the client.
    fn readable(pty: &Pty, ms: u16) -> bool {
        let mut fds = [PollFd::new(pty.master.as_fd(), PollFlags::POLLIN)];
        poll(&mut fds, PollTimeout::from(ms)).expect("poll") > 0
    }

    #[test]
    fn bytes_cross_the_pty_raw_both_ways_and_the_link_follows_replugs() {
        let link = Link::new(None, "delta-pty-test").expect("link");
        let mut pty = Pty::open().expect("pty");
        link.point(pty.slave_path()).expect("point");
        let mut client = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .open(link.path())
            .expect("open the link");
        // Bytes a cooked tty would eat or echo: NUL, ^C, ^D, CR, LF.
        let bytes = [0x00, 0x03, 0x04, b'\r', b'\n', 0xFF];
        client.write_all(&bytes).expect("client writes");
        let mut got = Vec::new();
        while got.len() < bytes.len() {
            assert!(readable(&pty, 5000), "the client's bytes arrive within 5 s");
            pty.read_into(&mut got, 64).expect("read");
        }
        assert_eq!(got, bytes, "no echo, no line discipline");
        pty.write(&bytes).expect("write");
        let mut back = [0u8; 6];
        client.read_exact(&mut back).expect("client reads");
        assert_eq!(back, bytes);

        drop(pty);
        drop(client);
        assert!(!link.path().exists(), "unplugged: the link dangles");
        let second = Pty::open().expect("second pty");
        link.point(second.slave_path()).expect("re-point");
        assert!(link.path().exists());
        assert_eq!(
            std::fs::read_link(link.path()).expect("link"),
            second.slave_path()
        );
        link.remove();
        assert!(std::fs::symlink_metadata(link.path()).is_err(), "removed");
    }
}
