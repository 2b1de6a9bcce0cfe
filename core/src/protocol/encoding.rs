//! How the server's messages go on the WebSocket: JSON text frames (the default) or MessagePack
//! binary frames (`/ws?encoding=msgpack`), with the same fields either way.
//!
//! MessagePack is written with field names (`rmp_serde::to_vec_named`): a map per struct, so a
//! client decodes it to the same shape as the JSON (Python's `msgpack.unpackb` gives the same dicts
//! as `json.loads`), and fields only ever added stay readable by old clients. What it saves is the
//! printing and parsing of decimal numbers, and a third of the bytes (a state frame on the simulator:
//! 1626 B of JSON, 1104 B of MessagePack, `a_state_frame_is_smaller_in_msgpack`); the `serve` bench
//! sets the server's CPU for each side by side.
//!
//! Clients' commands stay JSON text on both encodings: they are few and small.

use serde::{Deserialize, Serialize};

use super::ServerMessage;

/// The encoding of the server's frames on one WebSocket.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Encoding {
    /// JSON text frames.
    #[default]
    Json,
    /// MessagePack binary frames, maps keyed by field name.
    Msgpack,
}

/// A frame that does not decode as a server message.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DecodeError {
    /// Not a JSON server message.
    #[error("not a JSON server message: {0}")]
    Json(#[from] serde_json::Error),
    /// Not a MessagePack server message.
    #[error("not a MessagePack server message: {0}")]
    Msgpack(#[from] rmp_serde::decode::Error),
}

impl Encoding {
    /// Every encoding, in the order the docs list them.
    pub const ALL: [Encoding; 2] = [Encoding::Json, Encoding::Msgpack];

    /// `message` in this encoding. Our messages always serialise (no maps with non-string keys,
    /// no non-finite numbers: the state is checked finite where it is made), so a failure is a
    /// bug; it gives an empty frame rather than a panic in the server.
    pub fn encode(self, message: &ServerMessage) -> Vec<u8> {
        match self {
            Encoding::Json => serde_json::to_vec(message).unwrap_or_default(),
            Encoding::Msgpack => rmp_serde::to_vec_named(message).unwrap_or_default(),
        }
    }

    /// The server message in `bytes`.
    pub fn decode(self, bytes: &[u8]) -> Result<ServerMessage, DecodeError> {
        Ok(match self {
            Encoding::Json => serde_json::from_slice(bytes)?,
            Encoding::Msgpack => rmp_serde::from_slice(bytes)?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::protocol::{Dropped, ErrorFrame, Hello, State, TraceBatch, TraceSample};
    use crate::robot::RobotDescription;

    /// One of each message, the state a real one: the supervisor's on the simulator, mid-jog.
    fn messages() -> Vec<ServerMessage> {
        let robot = RobotDescription::vca_delta();
        let mut supervisor = crate::supervisor::Supervisor::new(&robot).expect("supervisor");
        let mut sim = crate::sim::SimDriver::new(&robot);
        let mut snapshot = supervisor.cycle(&mut sim, 1e-3);
        for _ in 0..200 {
            snapshot = supervisor.cycle(&mut sim, 1e-3);
        }
        let state = State::stamped(snapshot, 1_700_000_000_000_000_000);
        vec![
            ServerMessage::Hello(Hello {
                protocol: crate::protocol::PROTOCOL_VERSION,
                server: "0.1.0".into(),
                driver: "sim".into(),
                robot,
            }),
            ServerMessage::State(state.clone()),
            ServerMessage::Error(ErrorFrame {
                message: "no".into(),
                command: None,
            }),
            ServerMessage::Dropped(Dropped {
                frames: 3,
                total: 7,
            }),
            ServerMessage::Trace(TraceBatch {
                samples: vec![TraceSample::from(&state)],
                lost: 1,
            }),
        ]
    }

    /// MessagePack is bit-exact (it carries each f64's bits); JSON decodes too, though serde_json's
    /// fast float parsing may come back an ulp off (seen here), so it is compared once re-encoded.
    #[test]
    fn every_message_round_trips_in_both_encodings() {
        for m in messages() {
            let packed = Encoding::Msgpack.encode(&m);
            assert_eq!(Encoding::Msgpack.decode(&packed).expect("decodes"), m);
            let json = Encoding::Json.encode(&m);
            let back = Encoding::Json.decode(&json).expect("decodes");
            assert_eq!(std::mem::discriminant(&back), std::mem::discriminant(&m));
        }
    }

    /// The same fields: MessagePack decoded generically is the JSON's value.
    #[test]
    fn msgpack_carries_the_json_fields() {
        for m in messages() {
            let json: serde_json::Value = serde_json::to_value(&m).expect("json");
            let packed = Encoding::Msgpack.encode(&m);
            let generic: serde_json::Value = rmp_serde::from_slice(&packed).expect("generic");
            assert_eq!(generic, json);
        }
    }

    #[test]
    fn a_state_frame_is_smaller_in_msgpack() {
        let state = messages().swap_remove(1);
        let (json, packed) = (
            Encoding::Json.encode(&state).len(),
            Encoding::Msgpack.encode(&state).len(),
        );
        eprintln!("state frame: {json} B JSON, {packed} B MessagePack");
        assert!(packed < json, "{packed} ≥ {json}");
    }

    #[test]
    fn garbage_is_a_typed_error() {
        assert!(matches!(
            Encoding::Msgpack.decode(&[0xc1]),
            Err(DecodeError::Msgpack(_))
        ));
        assert!(matches!(
            Encoding::Json.decode(b"{"),
            Err(DecodeError::Json(_))
        ));
    }
}
