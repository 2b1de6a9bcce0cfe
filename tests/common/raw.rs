//! Raw HTTP/1.1 over TCP, for what a well-behaved client cannot send: unnormalised paths, headers
//! that never end, a connection from another loopback address (127.0.0.3) to tell peers apart.

use std::io::{Read, Write};
use std::net::{IpAddr, SocketAddr, TcpStream};
use std::time::Duration;

/// The server's address from its base URL (`http://127.0.0.1:PORT`).
pub fn addr(base: &str) -> SocketAddr {
    base.trim_start_matches("http://")
        .parse()
        .unwrap_or_else(|e| panic!("{base}: {e}"))
}

/// A TCP connection to `to`, from `from` when given (any loopback address).
pub fn connect(from: Option<IpAddr>, to: SocketAddr) -> TcpStream {
    let stream = match from {
        None => TcpStream::connect(to).expect("connect"),
        Some(ip) => {
            let runtime = tokio::runtime::Builder::new_current_thread()
                .enable_io()
                .build()
                .expect("runtime");
            runtime.block_on(async {
                let socket = tokio::net::TcpSocket::new_v4().expect("socket");
                socket.bind(SocketAddr::new(ip, 0)).expect("bind");
                let stream = socket.connect(to).await.expect("connect");
                stream.into_std().expect("a std stream")
            })
        }
    };
    stream.set_nonblocking(false).expect("blocking");
    stream
        .set_read_timeout(Some(Duration::from_secs(20)))
        .expect("timeout");
    stream
}

/// A reply: its status (0 when none came), head and body bytes.
#[derive(Debug)]
pub struct Reply {
    pub status: u16,
    pub head: String,
    pub body: Vec<u8>,
}

impl Reply {
    /// A header's value, by lower-case name.
    pub fn header(&self, name: &str) -> Option<String> {
        self.head.lines().find_map(|l| {
            let (k, v) = l.split_once(':')?;
            (k.trim().eq_ignore_ascii_case(name)).then(|| v.trim().to_owned())
        })
    }
}

/// Sends `method target` with `headers` (and `Connection: close`) from `from`, reads to the end.
pub fn request(
    from: Option<IpAddr>,
    to: SocketAddr,
    method: &str,
    target: &str,
    headers: &[(&str, &str)],
) -> Reply {
    let mut stream = connect(from, to);
    let mut head = format!("{method} {target} HTTP/1.1\r\nHost: {to}\r\nConnection: close\r\n");
    for (k, v) in headers {
        head.push_str(&format!("{k}: {v}\r\n"));
    }
    head.push_str("Content-Length: 0\r\n\r\n");
    stream.write_all(head.as_bytes()).expect("write");
    let mut bytes = Vec::new();
    // A reset after the reply (the server closing first) still leaves the reply read.
    let _ = stream.read_to_end(&mut bytes);
    parse(&bytes)
}

/// A reply's bytes, split.
pub fn parse(bytes: &[u8]) -> Reply {
    let split = bytes
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .unwrap_or(bytes.len());
    let head = String::from_utf8_lossy(&bytes[..split]).into_owned();
    let status = head
        .split(' ')
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    let body = bytes.get(split + 4..).unwrap_or_default().to_vec();
    Reply { status, head, body }
}
