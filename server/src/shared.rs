//! What every handler can reach: the source of states, the stream hub, the client registry, the
//! access policy, the recorder. Built once by [`serve`](crate::serve) and cloned into each request.

use std::path::PathBuf;
use std::sync::Arc;

use delta_core::protocol::Hello;
use tokio::sync::watch;

use crate::auth::Access;
use crate::clients::Clients;
use crate::drivers::serial::LinkCell;
use crate::lockout::Lockout;
use crate::record::Recorder;
use crate::source::Source;
use crate::streams::Hub;

/// What every handler can reach.
#[derive(Clone)]
pub struct Shared {
    pub source: Source,
    pub hub: Arc<Hub>,
    pub clients: Arc<Clients>,
    pub access: Arc<Access>,
    /// Failed token checks per peer.
    pub lockout: Arc<Lockout>,
    pub hello: Arc<Hello>,
    pub stream_hz: f64,
    /// The fastest stream a client may ask for: the loop rate.
    pub max_hz: f64,
    pub recorder: Option<Recorder>,
    /// The serial link's metrics (`GET /api/metrics`'s `link`); `None` without a link.
    pub link: Option<LinkCell>,
    pub shutdown: watch::Receiver<bool>,
    /// The web front end's files.
    pub web_dir: Arc<PathBuf>,
}
