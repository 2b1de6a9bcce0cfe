//! Who may talk to the server at all: tokens and origins.
//!
//! Bound to 127.0.0.1 or [::1] (the default), only this machine can connect, so local clients need no
//! token. Bound to anything else (0.0.0.0, a LAN address, another 127.x address), the server makes a
//! random token at start (or takes `--token`), prints the URL with it, and requires it for control
//! and, with `--private`, for viewing. A request carries it as `Authorization: Bearer TOKEN`, as the
//! `delta_token` cookie (set by visiting `/?token=TOKEN`, for browsers), or as a WebSocket subprotocol
//! `delta-token.TOKEN`. Tokens are compared in constant time and never logged.

use std::net::{IpAddr, SocketAddr};

use axum::http::HeaderMap;
use axum::http::header::{AUTHORIZATION, COOKIE, HOST, ORIGIN, SEC_WEBSOCKET_PROTOCOL};

/// The cookie a browser keeps the token in.
pub const COOKIE_NAME: &str = "delta_token";
/// The WebSocket subprotocol prefix that carries a token.
pub const SUBPROTOCOL_PREFIX: &str = "delta-token.";

/// The server's access policy.
#[derive(Clone)]
pub struct Access {
    token: Option<String>,
    private: bool,
    allowed_origins: Vec<String>,
}

impl std::fmt::Debug for Access {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // Never the token itself.
        f.debug_struct("Access")
            .field("token", &self.token.as_ref().map(|_| "<set>"))
            .field("private", &self.private)
            .field("allowed_origins", &self.allowed_origins)
            .finish()
    }
}

/// True for the addresses that only this machine can reach: exactly 127.0.0.1 and ::1.
pub fn is_local_only(addr: &SocketAddr) -> bool {
    match addr.ip() {
        IpAddr::V4(ip) => ip.octets() == [127, 0, 0, 1],
        IpAddr::V6(ip) => ip.is_loopback(),
    }
}

/// A fresh random token: 32 hex digits (128 bits) from the operating system's generator.
pub fn random_token() -> anyhow::Result<String> {
    let mut bytes = [0u8; 16];
    getrandom::fill(&mut bytes)
        .map_err(|e| anyhow::anyhow!("no random numbers for a token: {e}"))?;
    Ok(bytes.iter().map(|b| format!("{b:02x}")).collect())
}

/// Equality whose time depends only on the length of `secret`, never on where or whether `guess`
/// differs, nor on `guess`'s length: every byte of the secret is compared (against a zero past the
/// end of a shorter guess) and the differences are folded with OR, without an early exit.
pub(crate) fn constant_time_eq(guess: &str, secret: &str) -> bool {
    let (guess, secret) = (guess.as_bytes(), secret.as_bytes());
    let mut differ = u8::from(guess.len() != secret.len());
    for (i, s) in secret.iter().enumerate() {
        differ |= s ^ guess.get(i).copied().unwrap_or(0);
    }
    std::hint::black_box(differ) == 0
}

/// What a request showed of the token.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TokenCheck {
    /// No token is required here (a local-only server).
    NotRequired,
    /// One is required and the request showed none.
    Missing,
    /// It showed the right one.
    Right,
    /// It showed one or more, none of them right: a failed check, counted per peer
    /// ([`crate::lockout`]).
    Wrong,
}

impl TokenCheck {
    /// Whether the request may do what the token allows.
    pub fn passed(self) -> bool {
        matches!(self, Self::NotRequired | Self::Right)
    }
}

impl Access {
    /// The policy for a server bound to `addr`: `token` given or made when the address is not
    /// local-only.
    pub fn new(
        addr: &SocketAddr,
        token: Option<String>,
        private: bool,
        allowed_origins: Vec<String>,
    ) -> anyhow::Result<Self> {
        let token = match token {
            Some(t) => Some(t),
            None if is_local_only(addr) => None,
            None => Some(random_token()?),
        };
        Ok(Self {
            token,
            private,
            allowed_origins,
        })
    }

    /// The token, when one is required (for printing the URL once, never for logs).
    pub fn token(&self) -> Option<&str> {
        self.token.as_deref()
    }

    /// Whether the request's headers carry the right token (always true when none is required).
    pub fn authorised(&self, headers: &HeaderMap) -> bool {
        self.check(headers).passed()
    }

    /// What the request's headers show of the token.
    pub fn check(&self, headers: &HeaderMap) -> TokenCheck {
        let Some(token) = &self.token else {
            return TokenCheck::NotRequired;
        };
        let bearer = headers
            .get_all(AUTHORIZATION)
            .iter()
            .filter_map(|v| v.to_str().ok())
            .filter_map(|v| v.strip_prefix("Bearer "));
        let cookie = headers
            .get_all(COOKIE)
            .iter()
            .filter_map(|v| v.to_str().ok())
            .flat_map(|v| v.split(';'))
            .filter_map(|c| c.trim().strip_prefix(COOKIE_NAME)?.strip_prefix('='));
        let subprotocol = headers
            .get_all(SEC_WEBSOCKET_PROTOCOL)
            .iter()
            .filter_map(|v| v.to_str().ok())
            .flat_map(|v| v.split(','))
            .filter_map(|p| p.trim().strip_prefix(SUBPROTOCOL_PREFIX));
        // Check every candidate, so the time taken does not say which one matched.
        let (shown, right) = bearer
            .chain(cookie)
            .chain(subprotocol)
            .fold((false, false), |(_, ok), candidate| {
                (true, ok | constant_time_eq(candidate.trim(), token))
            });
        match (shown, right) {
            (_, true) => TokenCheck::Right,
            (true, false) => TokenCheck::Wrong,
            (false, false) => TokenCheck::Missing,
        }
    }

    /// Whether viewing (state, streams) needs the token too.
    pub fn viewing_needs_token(&self) -> bool {
        self.private && self.token.is_some()
    }

    /// Whether a WebSocket upgrade's `Origin` is acceptable: absent (not a browser), the server's own
    /// origin (same host and port as the request's `Host`), or one allowed with `--allow-origin`.
    pub fn origin_allowed(&self, headers: &HeaderMap) -> bool {
        let Some(origin) = headers.get(ORIGIN).and_then(|o| o.to_str().ok()) else {
            return true;
        };
        if self
            .allowed_origins
            .iter()
            .any(|a| a.trim_end_matches('/') == origin.trim_end_matches('/'))
        {
            return true;
        }
        let Some(host) = headers.get(HOST).and_then(|h| h.to_str().ok()) else {
            return false;
        };
        let authority = origin
            .strip_prefix("http://")
            .or_else(|| origin.strip_prefix("https://"));
        authority.is_some_and(|a| a.trim_end_matches('/').eq_ignore_ascii_case(host))
    }
}

#[cfg(test)]
mod tests {
    use axum::http::HeaderValue;

    use super::*;

    fn headers(pairs: &[(&str, &str)]) -> HeaderMap {
        let mut h = HeaderMap::new();
        for (k, v) in pairs {
            h.append(
                axum::http::HeaderName::from_bytes(k.as_bytes()).expect("name"),
                HeaderValue::from_str(v).expect("value"),
            );
        }
        h
    }

    #[test]
    fn local_only_means_exactly_127_0_0_1_or_ipv6_loopback() {
        assert!(is_local_only(&"127.0.0.1:8080".parse().expect("addr")));
        assert!(is_local_only(&"[::1]:8080".parse().expect("addr")));
        assert!(!is_local_only(&"127.0.0.2:8080".parse().expect("addr")));
        assert!(!is_local_only(&"0.0.0.0:8080".parse().expect("addr")));
    }

    /// Bound to every address, with the token `s3cret`.
    fn shared_with_token() -> Access {
        Access::new(
            &"0.0.0.0:1".parse().expect("addr"),
            Some("s3cret".into()),
            false,
            vec![],
        )
        .expect("access")
    }

    #[test]
    fn tokens_from_header_cookie_or_subprotocol() {
        let a = shared_with_token();
        assert!(!a.authorised(&headers(&[])));
        assert!(a.authorised(&headers(&[("authorization", "Bearer s3cret")])));
        assert!(!a.authorised(&headers(&[("authorization", "Bearer s3cre")])));
        assert!(a.authorised(&headers(&[("cookie", "a=b; delta_token=s3cret")])));
        assert!(a.authorised(&headers(&[(
            "sec-websocket-protocol",
            "json, delta-token.s3cret"
        )])));
        let local = Access::new(&"127.0.0.1:1".parse().expect("addr"), None, false, vec![])
            .expect("access");
        assert!(local.authorised(&headers(&[])), "local-only needs no token");
        assert_eq!(random_token().expect("token").len(), 32);
    }

    #[test]
    fn constant_time_equality_is_equality() {
        let secret = "0123456789abcdef0123456789abcdef";
        assert!(constant_time_eq(secret, secret));
        for guess in [
            "",
            "0",
            "0123456789abcdef0123456789abcde",
            "0123456789abcdef0123456789abcdef0",
            "1123456789abcdef0123456789abcdef",
            "0123456789abcdef0123456789abcdee",
            "0123456789abcdef\u{0}123456789abcdef",
        ] {
            assert!(!constant_time_eq(guess, secret), "{guess:?}");
        }
        // A guess that is the secret followed by zero bytes is still a different length.
        assert!(!constant_time_eq("ab\u{0}", "ab"));
        assert!(constant_time_eq("", ""));
        assert!(!constant_time_eq("a", ""));
    }

    #[test]
    fn a_shown_wrong_token_is_told_from_a_missing_one() {
        let a = shared_with_token();
        assert_eq!(a.check(&headers(&[])), TokenCheck::Missing);
        assert_eq!(
            a.check(&headers(&[("authorization", "Bearer nope")])),
            TokenCheck::Wrong
        );
        assert_eq!(
            a.check(&headers(&[
                ("authorization", "Bearer nope"),
                ("cookie", "delta_token=s3cret")
            ])),
            TokenCheck::Right
        );
        let local = Access::new(&"127.0.0.1:1".parse().expect("addr"), None, false, vec![])
            .expect("access");
        assert_eq!(
            local.check(&headers(&[("authorization", "Bearer x")])),
            TokenCheck::NotRequired
        );
    }

    #[test]
    fn origins() {
        let a = Access::new(
            &"127.0.0.1:1".parse().expect("addr"),
            None,
            false,
            vec!["http://lab:3000".into()],
        )
        .expect("access");
        assert!(a.origin_allowed(&headers(&[])), "no Origin: not a browser");
        assert!(a.origin_allowed(&headers(&[
            ("host", "127.0.0.1:8080"),
            ("origin", "http://127.0.0.1:8080")
        ])));
        assert!(!a.origin_allowed(&headers(&[
            ("host", "127.0.0.1:8080"),
            ("origin", "http://evil.example")
        ])));
        assert!(a.origin_allowed(&headers(&[
            ("host", "127.0.0.1:8080"),
            ("origin", "http://lab:3000")
        ])));
    }
}
