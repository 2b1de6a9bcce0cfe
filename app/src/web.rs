//! The browser entry point: `start(canvas_id)`, called by `web/index.html` once the WASM loads.
//!
//! The page is served by `delta-server`, so the app talks to `/ws` on the page's own origin
//! (`wss://` when the page came over HTTPS). Served by anything else (a static file server, a
//! file share) there is no server: with `?demo` in the URL the app runs the offline demo at once
//! ([`crate::offline_demo`]), and otherwise it does so when nothing answered within 5 s of loading.
//! A link that was ever up is never replaced by the demo. The tab title carries the link status
//! (`delta-teleop: connected`, `delta-teleop: offline demo`, see [`crate::page`]), and a failure to
//! start or a later panic is written into the page's `#status` element, so it shows as text rather
//! than a blank canvas.

use wasm_bindgen::JsCast as _;
use wasm_bindgen::prelude::*;

use crate::app::DeltaApp;
use crate::connection::LinkStatus;
use crate::page::set_document_title;

/// The element that shows load failures and panics.
const STATUS_ELEMENT: &str = "status";

/// Runs the app on the `<canvas>` with id `canvas_id`.
#[wasm_bindgen]
pub async fn start(canvas_id: String) -> Result<(), JsValue> {
    eframe::WebLogger::init(log::LevelFilter::Info).ok();
    // eframe installs its own panic hook here; ours goes on top of it and then defers to it.
    let runner = eframe::WebRunner::new();
    show_panics_in_page();

    let canvas = web_sys::window()
        .and_then(|w| w.document())
        .and_then(|d| d.get_element_by_id(&canvas_id))
        .ok_or_else(|| JsValue::from_str(&format!("no element with id `{canvas_id}`")))?
        .dyn_into::<web_sys::HtmlCanvasElement>()
        .map_err(|_| JsValue::from_str(&format!("`{canvas_id}` is not a <canvas>")))?;
    let url = server_url()?;
    let demo = asks_for_demo()?;
    if demo {
        log::info!("delta-teleop: offline demo (?demo)");
    } else {
        log::info!("delta-teleop: server at {url}");
        set_document_title(&LinkStatus::Connecting.title());
    }

    let mut options = eframe::WebOptions::default();
    // WebGL2 everywhere: WebGPU support in (headless) browsers varies, and the 3D view only needs
    // WebGL2 features. Its copy pipeline also assumes egui's pass has one sample and no depth.
    let mut setup = egui_wgpu::WgpuSetupCreateNew::without_display_handle();
    setup.instance_descriptor.backends = wgpu::Backends::GL;
    options.wgpu_options.wgpu_setup = setup.into();
    options.depth_buffer = 0;

    runner
        .start(
            canvas,
            options,
            // No token here: the server's cookie (set by visiting `/?token=...`) rides along
            // with the WebSocket to the same origin.
            Box::new(move |cc| {
                Ok(Box::new(if demo {
                    DeltaApp::demo(cc)
                } else {
                    DeltaApp::live_or_demo(cc, &url)
                }))
            }),
        )
        .await
}

/// `ws(s)://<this page's host>/ws?encoding=msgpack`: binary frames, which the page decodes without
/// parsing decimal numbers (a third fewer bytes too).
fn server_url() -> Result<String, JsValue> {
    let location = web_sys::window().ok_or("no window")?.location();
    let scheme = if location.protocol()? == "https:" {
        "wss:"
    } else {
        "ws:"
    };
    Ok(format!(
        "{scheme}//{}/ws?encoding=msgpack",
        location.host()?
    ))
}

/// True when the page's query names `demo` (`?demo`, `?demo=1`, `?x=y&demo`).
fn asks_for_demo() -> Result<bool, JsValue> {
    let search = web_sys::window().ok_or("no window")?.location().search()?;
    Ok(crate::offline_demo::query_asks_for_demo(&search))
}

/// Writes `text` into the page's status element.
fn show_in_page(text: &str) {
    let element = web_sys::window()
        .and_then(|w| w.document())
        .and_then(|d| d.get_element_by_id(STATUS_ELEMENT));
    if let Some(element) = element {
        element.set_text_content(Some(text));
    }
}

/// On a panic, say so in the page and the tab title, then let eframe's hook log it.
fn show_panics_in_page() {
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        show_in_page(&format!(
            "delta-teleop crashed: {info}. See the browser console for details."
        ));
        set_document_title("delta-teleop: crashed");
        previous(info);
    }));
}
