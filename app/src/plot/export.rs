//! "Export CSV": what the plots show, every sample of the shown window (not the decimated
//! lines), in the units the plots use, one column per line and a header naming each with its
//! unit. Natively the file is written to the working directory (or [`super::PlotView`]'s
//! `export_dir`); in the browser it is downloaded.

use std::fmt::Write as _;

use super::Tab;
use crate::history::{Channel, History};

/// One column after `t_s`: its header, the channel, and the factor from SI. Values are written
/// with 4 decimals: 0.1 mA, 0.1 µm, 0.0001°, 0.1 mN, finer than any sensor here.
struct Column {
    header: String,
    channel: Channel,
    scale: f64,
}

fn column(header: String, channel: Channel, scale: f64) -> Column {
    Column {
        header,
        channel,
        scale,
    }
}

/// The columns of `tab`, in order; the Currents tab also has a `j<n>_limiting` column (0 or 1)
/// per joint after its band.
fn columns(tab: Tab) -> Vec<Column> {
    let deg = 180.0 / std::f64::consts::PI;
    let axes = ["x", "y", "z"];
    match tab {
        Tab::Currents => (0..3)
            .flat_map(|j| {
                let n = j + 1;
                [
                    column(format!("j{n}_current_A"), Channel::Current(j), 1.0),
                    column(format!("j{n}_expected_A"), Channel::Expected(j), 1.0),
                    column(format!("j{n}_band_low_A"), Channel::BandLow(j), 1.0),
                    column(format!("j{n}_band_high_A"), Channel::BandHigh(j), 1.0),
                ]
            })
            .collect(),
        Tab::Angles => (0..3)
            .flat_map(|j| {
                let n = j + 1;
                [
                    column(format!("j{n}_angle_deg"), Channel::Angle(j), deg),
                    column(format!("j{n}_target_deg"), Channel::AngleTarget(j), deg),
                ]
            })
            .collect(),
        Tab::EndEffector => (0..3)
            .flat_map(|a| {
                let x = axes[a];
                [
                    column(format!("{x}_mm"), Channel::Position(a), 1e3),
                    column(format!("{x}_target_mm"), Channel::Target(a), 1e3),
                ]
            })
            .collect(),
        Tab::Forces => (0..3)
            .map(|a| column(format!("push_{}_N", axes[a]), Channel::ForceExt(a), 1.0))
            .chain([column("wall_z_N".to_owned(), Channel::ForceWall, 1.0)])
            .collect(),
    }
}

/// The samples of `history` in `t0..=t1`, s, as CSV: a header (`t_s` and each column of `tab`
/// with its unit), then one row per sample, oldest first. A value not known (the limit's band
/// while the limit is off) is an empty field.
pub fn csv(history: &History, tab: Tab, t0: f64, t1: f64) -> String {
    let columns = columns(tab);
    let mut out = String::from("t_s");
    for c in &columns {
        out.push(',');
        out.push_str(&c.header);
    }
    if tab == Tab::Currents {
        for n in 1..=3 {
            let _ = write!(out, ",j{n}_limiting");
        }
    }
    out.push('\n');
    for row in history.rows(history.window(t1, t1 - t0)) {
        let _ = write!(out, "{:.4}", row.t);
        for c in &columns {
            let v = f64::from(row.get(c.channel)) * c.scale;
            out.push(',');
            if v.is_finite() {
                let _ = write!(out, "{v:.4}");
            }
        }
        if tab == Tab::Currents {
            for limiting in row.limiting {
                out.push_str(if limiting { ",1" } else { ",0" });
            }
        }
        out.push('\n');
    }
    out
}

/// `delta-teleop-<tab>-<ms since the Unix epoch>.csv`.
pub fn file_name(tab: Tab) -> String {
    format!("delta-teleop-{}-{}.csv", tab.slug(), now_ms())
}

#[cfg(not(target_arch = "wasm32"))]
fn now_ms() -> u128 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_millis())
}

#[cfg(target_arch = "wasm32")]
fn now_ms() -> u128 {
    web_sys::js_sys::Date::now().max(0.0) as u128
}

/// Writes `csv` to `path`; the path written, as shown.
#[cfg(not(target_arch = "wasm32"))]
pub fn write(path: &std::path::Path, csv: &str) -> Result<String, String> {
    std::fs::write(path, csv).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    log::info!("plots exported to {}", path.display());
    Ok(path.display().to_string())
}

/// Hands `csv` to the browser as a download named `name`: a Blob, an object URL, and a click on
/// a detached `<a download>`; the URL is revoked a minute later.
#[cfg(target_arch = "wasm32")]
pub fn download(name: &str, csv: &str) -> Result<(), String> {
    use wasm_bindgen::JsCast as _;
    use web_sys::js_sys::Array;

    let js = |e: wasm_bindgen::JsValue| format!("{e:?}");
    let window = web_sys::window().ok_or("no window")?;
    let document = window.document().ok_or("no document")?;
    let parts = Array::of1(&wasm_bindgen::JsValue::from_str(csv));
    let options = web_sys::BlobPropertyBag::new();
    options.set_type("text/csv;charset=utf-8");
    let blob = web_sys::Blob::new_with_str_sequence_and_options(&parts, &options).map_err(js)?;
    let url = web_sys::Url::create_object_url_with_blob(&blob).map_err(js)?;
    let anchor: web_sys::HtmlAnchorElement = document
        .create_element("a")
        .map_err(js)?
        .dyn_into()
        .map_err(|_| "not an anchor".to_owned())?;
    anchor.set_href(&url);
    anchor.set_download(name);
    anchor.click();
    // Revoked a while later, not at once: a browser may still be reading the Blob when the
    // click returns.
    let revoke = wasm_bindgen::closure::Closure::once_into_js(move || {
        let _ = web_sys::Url::revoke_object_url(&url);
    });
    window
        .set_timeout_with_callback_and_timeout_and_arguments_0(revoke.unchecked_ref(), 60_000)
        .map_err(js)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use delta_core::protocol::{Snapshot, State};

    use super::*;

    fn history() -> History {
        let mut h = History::default();
        for k in 0..100 {
            let mut s = State::from(Snapshot::default());
            s.snapshot.t = f64::from(k) * 0.1;
            s.snapshot.compliance.enabled = k >= 50;
            s.snapshot.compliance.margin = 0.25;
            s.snapshot.joints[0].current = 0.5;
            s.snapshot.joints[0].current_expected = 0.375;
            s.snapshot.joints[2].theta = std::f64::consts::FRAC_PI_4;
            s.snapshot.ee = [0.001, -0.002, 0.15];
            s.snapshot.force_ext = [0.0, 1.5, 0.0];
            h.push(&s);
        }
        h
    }

    fn lines(csv: &str) -> Vec<Vec<String>> {
        csv.lines()
            .map(|l| l.split(',').map(str::to_owned).collect())
            .collect()
    }

    #[test]
    fn currents_have_a_header_with_units_and_a_row_per_sample_of_the_window() {
        let csv = csv(&history(), Tab::Currents, 6.95, 9.95);
        let rows = lines(&csv);
        assert_eq!(
            rows[0][..5],
            [
                "t_s",
                "j1_current_A",
                "j1_expected_A",
                "j1_band_low_A",
                "j1_band_high_A"
            ]
        );
        assert_eq!(rows[0].last().map(String::as_str), Some("j3_limiting"));
        assert_eq!(rows[0].len(), 1 + 12 + 3);
        assert_eq!(rows.len(), 1 + 30, "7.0 s to 9.9 s in 0.1 s steps");
        assert_eq!(
            rows[1][..5],
            ["7.0000", "0.5000", "0.3750", "0.1250", "0.6250"]
        );
        assert!(rows.iter().all(|r| r.len() == rows[0].len()));
    }

    #[test]
    fn an_unknown_band_is_an_empty_field_and_units_are_the_plots() {
        let h = history();
        let rows = lines(&csv(&h, Tab::Currents, 0.0, 0.05));
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[1][3..5], ["", ""], "limit off");
        let angles = lines(&csv(&h, Tab::Angles, 0.0, 0.05));
        assert_eq!(angles[0][5..7], ["j3_angle_deg", "j3_target_deg"]);
        assert_eq!(angles[1][5], "45.0000");
        let ee = lines(&csv(&h, Tab::EndEffector, 0.0, 0.05));
        assert_eq!(ee[0][1..3], ["x_mm", "x_target_mm"]);
        assert_eq!(
            [&ee[1][1], &ee[1][3], &ee[1][5]],
            ["1.0000", "-2.0000", "150.0000"]
        );
        let forces = lines(&csv(&h, Tab::Forces, 0.0, 0.05));
        assert_eq!(
            forces[0],
            ["t_s", "push_x_N", "push_y_N", "push_z_N", "wall_z_N"]
        );
        assert_eq!(forces[1][2], "1.5000");
    }

    #[test]
    fn file_names_say_what_was_exported() {
        let name = file_name(Tab::EndEffector);
        assert!(name.starts_with("delta-teleop-end-effector-") && name.ends_with(".csv"));
    }
}
