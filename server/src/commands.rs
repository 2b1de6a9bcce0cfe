//! The one path for every command, REST and WebSocket alike: check the token, the operator and the
//! rate, then run the command on the robot (or the server's own commands: claim, release, replay)
//! and record it, naming the sender by [`Clients::label`](crate::clients::Clients::label), never by
//! anything secret.

use axum::http::StatusCode;
use delta_core::protocol::{Claim, ClientMessage};
use delta_core::supervisor::{Command, Outcome};

use crate::clients::{Lease, Refusal, Who};
use crate::clock::now_ns;
use crate::error::ApiError;
use crate::record::CommandRecord;
use crate::shared::Shared;

/// What a command did.
pub enum Reply {
    /// A robot command: the target after it.
    Moved(Outcome),
    /// Control taken; an HTTP client's lease.
    Claimed(Option<Lease>),
    /// A fault injected: the `t_ns` of the cycle it began acting in.
    Injected(Outcome, u64),
    /// Done, nothing to report.
    Done,
}

/// Refuses a command without the token.
pub fn authorised(authorised: bool) -> Result<(), ApiError> {
    if authorised {
        Ok(())
    } else {
        Err(ApiError::unauthorised("to command the robot"))
    }
}

/// Runs `message` for `who`.
pub async fn handle(
    shared: &Shared,
    who: &Who,
    authorised: bool,
    message: &ClientMessage,
) -> Result<Reply, ApiError> {
    self::authorised(authorised)?;
    let estop = matches!(message, ClientMessage::Estop);
    match message {
        ClientMessage::Claim(Claim { name }) => {
            shared.clients.permit(who, false).or_else(|e| match e {
                // Claiming is how one asks for control: only the rate limit applies here.
                Refusal::Held { .. } => Ok(()),
                other => Err(other),
            })?;
            return Ok(Reply::Claimed(shared.clients.claim(who, name.as_deref())?));
        }
        ClientMessage::Release => {
            shared.clients.release(who)?;
            return Ok(Reply::Done);
        }
        _ => shared.clients.permit(who, estop)?,
    }
    // Every number of every message, robot's or server's, through the one check.
    message.check_numbers()?;
    if let ClientMessage::Replay(control) = message {
        let replay = shared.source.replay().ok_or_else(|| {
            ApiError::new(
                StatusCode::CONFLICT,
                "this server is live, not replaying a recording",
            )
        })?;
        replay.control(*control)?;
        return Ok(Reply::Done);
    }
    let command = Command::try_from(message)?;
    let (outcome, t_ns) = shared.source.submit_stamped(command).await?;
    if let Some(recorder) = &shared.recorder {
        recorder.command(CommandRecord {
            t_ns: now_ns(),
            client: shared.clients.label(who),
            command: message.clone(),
        });
    }
    Ok(match message {
        ClientMessage::InjectFault(_) => Reply::Injected(outcome, t_ns),
        _ => Reply::Moved(outcome),
    })
}
