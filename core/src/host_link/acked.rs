//! The commands the board acknowledges (`Config`, `SetEncoders`, `ClearFaults`), one at a time:
//! each is sent, and sent again every [`RETRY_US`] until its `Ack`, at most [`TRIES`] times
//! (SERIAL.md section 11: they are idempotent, so a missed `Ack` costs a resend and nothing else).
//! A `Nack`, or no `Ack` after the last try, ends the queue with an error.

use std::collections::VecDeque;

use crate::link::{Ack, Message, MessageType, Nack};

/// Between tries, µs.
pub const RETRY_US: u64 = 100_000;
/// Tries before giving up.
pub const TRIES: u8 = 3;
/// Commands queued at most (a start-up step queues two or three).
const CAPACITY: usize = 8;

/// Why the queue stopped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AckError {
    /// The board refused it.
    Nacked {
        /// What.
        message: MessageType,
        /// Why.
        nack: Nack,
    },
    /// No `Ack` after [`TRIES`] tries.
    NoAck {
        /// What.
        message: MessageType,
    },
    /// More queued than the queue holds (a bug: each step queues a few).
    Full,
}

impl std::fmt::Display for AckError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AckError::Nacked { message, nack } => write!(
                f,
                "the board refused {} ({:?}, detail {})",
                message.name(),
                nack.reason,
                nack.detail
            ),
            AckError::NoAck { message } => write!(
                f,
                "the board did not acknowledge {} after {TRIES} tries {} ms apart",
                message.name(),
                RETRY_US / 1000
            ),
            AckError::Full => f.write_str("too many commands waiting for the board"),
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct Pending {
    message: Message,
    sent_us: u64,
    tries: u8,
}

/// The queue.
#[derive(Debug, Clone, Default)]
pub struct Acked {
    queue: VecDeque<Message>,
    pending: Option<Pending>,
}

impl Acked {
    /// Queues `message`.
    pub fn push(&mut self, message: Message) -> Result<(), AckError> {
        if self.queue.len() >= CAPACITY {
            return Err(AckError::Full);
        }
        self.queue.push_back(message);
        Ok(())
    }

    /// Forgets everything queued and waiting (the coils are being stopped, or the link is gone).
    pub fn clear(&mut self) {
        self.queue.clear();
        self.pending = None;
    }

    /// Nothing queued or waiting.
    pub fn idle(&self) -> bool {
        self.queue.is_empty() && self.pending.is_none()
    }

    /// What to send now, if anything: the next command, or the waiting one again.
    pub fn poll(&mut self, now_us: u64) -> Result<Option<Message>, AckError> {
        match &mut self.pending {
            Some(p) if now_us.saturating_sub(p.sent_us) >= RETRY_US => {
                if p.tries >= TRIES {
                    let message = p.message.message_type();
                    self.clear();
                    return Err(AckError::NoAck { message });
                }
                p.tries += 1;
                p.sent_us = now_us;
                Ok(Some(p.message))
            }
            Some(_) => Ok(None),
            None => Ok(self.queue.pop_front().inspect(|&message| {
                self.pending = Some(Pending {
                    message,
                    sent_us: now_us,
                    tries: 1,
                });
            })),
        }
    }

    /// An `Ack` arrived; true when it was the waited-for command's (any of its tries: the board
    /// acknowledges each, and the commands are idempotent).
    pub fn on_ack(&mut self, ack: &Ack) -> bool {
        match self.pending {
            Some(p) if p.message.message_type().code() == ack.msg_type.code() => {
                self.pending = None;
                true
            }
            _ => false,
        }
    }

    /// A `Nack` arrived: the waited-for command's ends the queue.
    pub fn on_nack(&mut self, nack: &Nack) -> Result<(), AckError> {
        match self.pending {
            Some(p) if p.message.message_type().code() == nack.msg_type => {
                let message = p.message.message_type();
                self.clear();
                Err(AckError::Nacked {
                    message,
                    nack: *nack,
                })
            }
            _ => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::{ClearFaults, FaultBits, NackReason};

    fn clear() -> Message {
        Message::ClearFaults(ClearFaults {
            mask: FaultBits::ALL,
        })
    }

    #[test]
    fn one_at_a_time_resent_until_acknowledged_or_given_up() {
        let mut q = Acked::default();
        q.push(clear()).expect("room");
        q.push(Message::Heartbeat).expect("room");
        assert_eq!(q.poll(0), Ok(Some(clear())));
        assert_eq!(q.poll(50_000), Ok(None), "waits for the Ack");
        assert_eq!(q.poll(100_000), Ok(Some(clear())), "resent");
        let ack = Ack {
            seq: 1,
            msg_type: MessageType::ClearFaults,
        };
        assert!(q.on_ack(&ack));
        assert_eq!(q.poll(100_001), Ok(Some(Message::Heartbeat)));
        assert_eq!(q.poll(200_001), Ok(Some(Message::Heartbeat)));
        assert_eq!(q.poll(300_001), Ok(Some(Message::Heartbeat)));
        assert_eq!(
            q.poll(400_001),
            Err(AckError::NoAck {
                message: MessageType::Heartbeat
            })
        );
        assert!(q.idle());
    }

    #[test]
    fn a_nack_ends_the_queue() {
        let mut q = Acked::default();
        q.push(clear()).expect("room");
        q.push(clear()).expect("room");
        q.poll(0).expect("sent");
        let nack = Nack {
            seq: 0,
            msg_type: MessageType::ClearFaults.code(),
            reason: NackReason::BadField,
            detail: 0,
        };
        let e = q.on_nack(&nack).expect_err("refused");
        assert!(e.to_string().contains("refused ClearFaults"), "{e}");
        assert!(q.idle());
    }
}
