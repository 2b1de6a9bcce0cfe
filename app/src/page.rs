//! What the app tells the page or window it runs in: the title (`delta-teleop: connected`), and in
//! the browser a status on `<body>` for end-to-end tests to wait on instead of sleeping:
//!
//! - `data-link`: the link's status word (`connecting`, `connected`, `disconnected`, `offline`,
//!   `offline demo`);
//! - `data-states`: state frames taken in since the link last came up;
//! - `data-focused`: `true` once a frame has run with the keyboard (eframe drops key events while
//!   the page has not given the canvas focus);
//! - `data-sent`: commands sent since the link last came up, and `data-jogs` the step jogs among
//!   them (a jog key or button), so a test knows its key press was seen;
//! - `data-lag-ms`: how far behind the server the state frames are taken in ([`crate::lag`]);
//! - `data-estop`: `true` while the latest state has the e-stop latched;
//! - `data-limiting`: `true` while the latest state has a joint held by its current limit;
//! - `data-target-z-um`: the target's height in the latest state, µm (empty before one), so a
//!   test sees a jog take effect.
//!
//! The app fills in one [`PageStatus`] a frame on every platform; only this module knows where it
//! goes (the window title natively, the tab title and `<body>` in the browser).

use crate::connection::LinkStatus;

/// The app's status as the page shows it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PageStatus {
    /// The link's status.
    pub link: LinkStatus,
    /// State frames taken in since the link came up.
    pub states: u64,
    /// The app has the keyboard.
    pub focused: bool,
    /// Commands sent since the link came up.
    pub sent: u64,
    /// Step jogs sent since the link came up.
    pub jogs: u64,
    /// How far behind the server the state frames are taken in, ms.
    pub lag_ms: u64,
    /// The e-stop is latched.
    pub estop: bool,
    /// A joint is limiting.
    pub limiting: bool,
    /// The target's height in the latest state, µm.
    pub target_z_um: Option<i64>,
}

impl PageStatus {
    /// The `data-*` attributes of `<body>`, name and value, in the order the module doc lists them.
    pub fn attributes(&self) -> [(&'static str, String); 9] {
        [
            ("data-link", self.link.label().to_owned()),
            ("data-states", self.states.to_string()),
            ("data-focused", self.focused.to_string()),
            ("data-sent", self.sent.to_string()),
            ("data-jogs", self.jogs.to_string()),
            ("data-lag-ms", self.lag_ms.to_string()),
            ("data-estop", self.estop.to_string()),
            ("data-limiting", self.limiting.to_string()),
            (
                "data-target-z-um",
                self.target_z_um.map(|z| z.to_string()).unwrap_or_default(),
            ),
        ]
    }
}

/// Shows `status`, where it differs from `shown` (what was shown last), and remembers it.
pub fn show(ctx: &egui::Context, status: PageStatus, shown: &mut Option<PageStatus>) {
    if *shown == Some(status) {
        return;
    }
    if shown.is_none_or(|s| s.link != status.link) {
        show_title(ctx, &status.link.title());
    }
    #[cfg(target_arch = "wasm32")]
    write_attributes(&status);
    *shown = Some(status);
}

/// Sets the window title (native) or the tab title (web).
pub fn show_title(ctx: &egui::Context, title: &str) {
    #[cfg(target_arch = "wasm32")]
    {
        let _ = ctx;
        set_document_title(title);
    }
    #[cfg(not(target_arch = "wasm32"))]
    ctx.send_viewport_cmd(egui::ViewportCommand::Title(title.to_owned()));
}

/// Sets `document.title`: for the browser entry point, before there is an egui context or after a
/// panic.
#[cfg(target_arch = "wasm32")]
pub fn set_document_title(title: &str) {
    if let Some(document) = web_sys::window().and_then(|w| w.document()) {
        document.set_title(title);
    }
}

#[cfg(target_arch = "wasm32")]
fn write_attributes(status: &PageStatus) {
    let Some(body) = web_sys::window()
        .and_then(|w| w.document())
        .and_then(|d| d.body())
    else {
        return;
    };
    for (name, value) in status.attributes() {
        if let Err(e) = body.set_attribute(name, &value) {
            log::warn!("cannot set {name} on <body>: {e:?}");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn attributes_are_exact() {
        let status = PageStatus {
            link: LinkStatus::Connected,
            states: 12,
            focused: true,
            sent: 1,
            jogs: 1,
            lag_ms: 40,
            estop: false,
            limiting: true,
            target_z_um: Some(-170_000),
        };
        let attributes = status.attributes().map(|(n, v)| format!("{n}={v}"));
        assert_eq!(
            attributes,
            [
                "data-link=connected",
                "data-states=12",
                "data-focused=true",
                "data-sent=1",
                "data-jogs=1",
                "data-lag-ms=40",
                "data-estop=false",
                "data-limiting=true",
                "data-target-z-um=-170000"
            ]
        );
    }
}
