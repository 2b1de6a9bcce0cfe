//! Keeps `docs/SERIAL.md`, `firmware/include/delta_link.h` and the firmware's host test in step with
//! the code: the byte tables, the rate table, the C defines and the golden frames in those files are
//! rendered here from the layout tables, and the files must hold them verbatim between their
//! `BEGIN GENERATED name` / `END GENERATED name` markers.
//!
//! After a deliberate change, `DELTA_LINK_BLESS=1 cargo test -p delta-core link::docs_sync`
//! rewrites those sections (and only those).

use std::fmt::Write as _;
use std::path::PathBuf;

use super::LINK_VERSION;
use super::bits::{Capabilities, ConfigFlags, FaultBits, SetpointFlags, StatusBits};
use super::config::{ADC_FULL_SCALE_Q4, DEFAULT_WATCHDOG_MS, Mode, NOMINAL_ADC_ZERO_Q4};
use super::crc;
use super::decoder::DECODER_CAPACITY;
use super::fixed::{
    ALPHA_FRAC_BITS, CURRENT_FRAC_BITS, KD_FRAC_BITS, KI_FRAC_BITS, KP_FRAC_BITS, LIMITER_FRAC_BITS,
};
use super::frame::{self, CRC_SIZE, HEADER_SIZE, MAX_BODY, MAX_WIRE};
use super::golden::golden;
use super::layout::Ty;
use super::message::{MAX_PAYLOAD, MessageType};
use super::rates::rate_table_markdown;
use super::report::{NO_JOINT, NackReason};

fn repo(path: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(path)
}

fn hex(bytes: &[u8]) -> String {
    bytes
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect::<Vec<_>>()
        .join(" ")
}

fn rust_ty(f: &super::layout::Field) -> String {
    let t = match f.ty {
        Ty::U8 => "u8",
        Ty::U16 => "u16",
        Ty::I16 => "i16",
        Ty::U32 => "u32",
        Ty::I32 => "i32",
    };
    if f.count == 1 {
        t.to_string()
    } else {
        format!("{t}[{}]", f.count)
    }
}

/// `CamelCase` → `CAMEL_CASE` (`EStop` → `ESTOP`).
fn upper_snake(name: &str) -> String {
    let mut out = String::new();
    let mut prev_lower = false;
    for c in name.chars() {
        if c.is_ascii_uppercase() && prev_lower {
            out.push('_');
        }
        prev_lower = c.is_ascii_lowercase() || c.is_ascii_digit();
        out.push(c.to_ascii_uppercase());
    }
    out
}

fn layout_markdown(t: MessageType) -> String {
    let dir = if t.from_board() {
        "board → PC"
    } else {
        "PC → board"
    };
    let mut s = format!(
        "Type `0x{:02X}`, {dir}. Payload {} bytes; frame body {} bytes; on the wire {} bytes (COBS + delimiter).\n",
        t.code(),
        t.payload_size(),
        t.body_size(),
        t.wire_size()
    );
    if t.fields().is_empty() {
        s.push_str("\nNo payload.\n");
        return s;
    }
    s.push_str(
        "\n| offset | size | type | field | unit | meaning |\n|---:|---:|---|---|---|---|\n",
    );
    let mut offset = 0;
    for f in t.fields() {
        let _ = writeln!(
            s,
            "| {offset} | {} | {} | `{}` | {} | {} |",
            f.size(),
            rust_ty(f),
            f.name,
            f.unit,
            f.meaning.replace('|', "\\|")
        );
        offset += f.size();
    }
    s
}

fn golden_markdown() -> String {
    let mut s = String::from(
        "| frame | seq | body before COBS (header, payload, CRC) | on the wire |\n|---|---:|---|---|\n",
    );
    for g in golden() {
        let (body, n) = frame::body(LINK_VERSION, g.seq, &g.message);
        let _ = writeln!(
            s,
            "| {} | {} | `{}` | `{}` |",
            g.name,
            g.seq,
            hex(&body[..n]),
            hex(g.wire)
        );
    }
    s
}

fn bits_defines<T: Copy>(
    s: &mut String,
    prefix: &str,
    names: &[(T, &str)],
    bits: impl Fn(T) -> u32,
) {
    for (b, name) in names {
        let v = bits(*b);
        let _ = writeln!(
            s,
            "#define DL_{prefix}_{} (1u << {})",
            name.to_ascii_uppercase(),
            v.trailing_zeros()
        );
    }
}

fn c_defines() -> String {
    let mut s = String::new();
    let _ = writeln!(s, "#define DL_LINK_VERSION {LINK_VERSION}u");
    let _ = writeln!(s, "#define DL_HEADER_SIZE {HEADER_SIZE}u");
    let _ = writeln!(s, "#define DL_CRC_SIZE {CRC_SIZE}u");
    let _ = writeln!(s, "#define DL_MAX_PAYLOAD {MAX_PAYLOAD}u");
    let _ = writeln!(s, "#define DL_MAX_BODY {MAX_BODY}u");
    let _ = writeln!(s, "#define DL_MAX_ENCODED {}u", MAX_WIRE - 1);
    let _ = writeln!(s, "#define DL_MAX_WIRE {MAX_WIRE}u");
    let _ = writeln!(s, "#define DL_PC_DECODER_CAPACITY {DECODER_CAPACITY}u");
    let _ = writeln!(s, "#define DL_CRC_POLY 0x{:04X}u", crc::POLY);
    let _ = writeln!(s, "#define DL_CRC_INIT 0x{:04X}u", crc::INIT);
    let _ = writeln!(s, "#define DL_CRC_CHECK 0x{:04X}u", crc::CHECK);
    s.push_str("\n/* Message type codes (byte 1 of the body). */\n");
    for t in MessageType::ALL {
        let _ = writeln!(
            s,
            "#define DL_T_{} 0x{:02X}u",
            upper_snake(t.name()),
            t.code()
        );
    }
    s.push_str("\n/* Payload sizes, bytes. */\n");
    for t in MessageType::ALL {
        let _ = writeln!(
            s,
            "#define DL_SIZE_{} {}u",
            upper_snake(t.name()),
            t.payload_size()
        );
    }
    s.push_str("\n/* Bytes on the wire (COBS-encoded body and delimiter). */\n");
    for t in MessageType::ALL {
        let _ = writeln!(
            s,
            "#define DL_WIRE_{} {}u",
            upper_snake(t.name()),
            t.wire_size()
        );
    }
    s.push_str(
        "\n/* Field offsets within the payload, bytes; arrays are per joint, joint 0 first. */\n",
    );
    for t in MessageType::ALL {
        let mut offset = 0;
        for f in t.fields() {
            let ty = if f.count == 1 {
                f.ty.c_name().to_string()
            } else {
                format!("{}[{}]", f.ty.c_name(), f.count)
            };
            let _ = writeln!(
                s,
                "#define DL_OFF_{}_{} {offset}u /* {ty} */",
                upper_snake(t.name()),
                f.name.to_ascii_uppercase()
            );
            offset += f.size();
        }
    }
    s.push_str("\n/* Modes (Config.mode, Telemetry.mode). */\n");
    for m in Mode::ALL {
        let _ = writeln!(
            s,
            "#define DL_MODE_{} {}u",
            upper_snake(&format!("{m:?}")),
            m as u8
        );
    }
    s.push_str("\n/* Nack reasons (Nack.reason). */\n");
    for r in NackReason::ALL {
        let _ = writeln!(
            s,
            "#define DL_NACK_{} {}u",
            upper_snake(&format!("{r:?}")),
            r as u8
        );
    }
    s.push_str("\n/* HelloReply.capabilities. */\n");
    bits_defines(&mut s, "CAP", Capabilities::NAMES, |b| b.bits().into());
    s.push_str("\n/* Telemetry.status (not latched). */\n");
    bits_defines(&mut s, "ST", StatusBits::NAMES, |b| b.bits().into());
    s.push_str("\n/* Telemetry.faults, Fault.latched/raised, ClearFaults.mask (latched). */\n");
    bits_defines(&mut s, "FLT", FaultBits::NAMES, |b| b.bits().into());
    s.push_str("\n/* Config.flags and Setpoint.flags; other bits must be zero. */\n");
    bits_defines(&mut s, "CFG", ConfigFlags::NAMES, |b| b.bits().into());
    bits_defines(&mut s, "SP", SetpointFlags::NAMES, |b| b.bits().into());
    s.push_str("\n/* Fixed-point fraction bits (value = raw / 2^bits). */\n");
    for (name, bits) in [
        ("KP", KP_FRAC_BITS),
        ("KI", KI_FRAC_BITS),
        ("KD", KD_FRAC_BITS),
        ("ALPHA", ALPHA_FRAC_BITS),
        ("LIMITER", LIMITER_FRAC_BITS),
        ("CURRENT", CURRENT_FRAC_BITS),
    ] {
        let _ = writeln!(s, "#define DL_{name}_FRAC_BITS {bits}u");
    }
    s.push_str("\n/* Other constants. */\n");
    let _ = writeln!(s, "#define DL_DEFAULT_WATCHDOG_MS {DEFAULT_WATCHDOG_MS}u");
    let _ = writeln!(s, "#define DL_NOMINAL_ADC_ZERO_Q4 {NOMINAL_ADC_ZERO_Q4}u");
    let _ = writeln!(s, "#define DL_ADC_FULL_SCALE_Q4 {ADC_FULL_SCALE_Q4}u");
    let _ = writeln!(s, "#define DL_NO_JOINT 0x{NO_JOINT:02X}u");
    s
}

fn c_golden() -> String {
    let mut s = String::new();
    for g in golden() {
        let bytes: Vec<String> = g.wire.iter().map(|b| format!("0x{b:02x}")).collect();
        let _ = writeln!(s, "static const uint8_t golden_{}[] = {{", g.name);
        for line in bytes.chunks(12) {
            let _ = writeln!(s, "    {},", line.join(", "));
        }
        s.push_str("};\n");
        let _ = writeln!(
            s,
            "static const uint16_t golden_{}_seq = {}u;",
            g.name, g.seq
        );
    }
    s
}

/// Checks (or with `DELTA_LINK_BLESS=1` rewrites) the sections of `path`.
fn sync(path: &str, sections: &[(String, String)], open: &str, close: &str) -> Vec<String> {
    let file = repo(path);
    let text = match std::fs::read_to_string(&file) {
        Ok(t) => t,
        Err(e) => return vec![format!("{path}: {e}")],
    };
    let bless = std::env::var_os("DELTA_LINK_BLESS").is_some();
    let mut out = text.clone();
    let mut problems = Vec::new();
    for (name, content) in sections {
        let begin = format!("{open}BEGIN GENERATED {name}{close}\n");
        let end = format!("{open}END GENERATED {name}{close}");
        let (Some(b), Some(e)) = (out.find(&begin), out.find(&end)) else {
            problems.push(format!("{path}: no `{begin}` … `{end}` markers"));
            continue;
        };
        let start = b + begin.len();
        if e < start {
            problems.push(format!("{path}: markers of {name} out of order"));
            continue;
        }
        if out[start..e] != **content {
            if bless {
                out.replace_range(start..e, content);
            } else {
                problems.push(format!(
                    "{path}: section {name} differs; expected:\n{content}"
                ));
            }
        }
    }
    if bless
        && out != text
        && let Err(e) = std::fs::write(&file, out)
    {
        problems.push(format!("{path}: {e}"));
    }
    problems
}

#[test]
fn serial_md_prints_the_tables_and_frames_of_the_code() {
    let mut sections: Vec<(String, String)> = MessageType::ALL
        .iter()
        .map(|t| (format!("layout {}", t.name()), layout_markdown(*t)))
        .collect();
    sections.push(("rates".into(), rate_table_markdown(1000)));
    sections.push(("golden".into(), golden_markdown()));
    let problems = sync("docs/SERIAL.md", &sections, "<!-- ", " -->");
    assert!(
        problems.is_empty(),
        "{}\n(after a deliberate change: DELTA_LINK_BLESS=1)",
        problems.join("\n")
    );
}

#[test]
fn the_c_header_defines_the_layout_of_the_code() {
    let problems = sync(
        "firmware/include/delta_link.h",
        &[("defines".into(), c_defines())],
        "/* ",
        " */",
    );
    assert!(
        problems.is_empty(),
        "{}\n(after a deliberate change: DELTA_LINK_BLESS=1)",
        problems.join("\n")
    );
}

#[test]
fn the_c_host_test_checks_the_golden_frames() {
    let problems = sync(
        "firmware/test/test_delta_link.c",
        &[("golden".into(), c_golden())],
        "/* ",
        " */",
    );
    assert!(
        problems.is_empty(),
        "{}\n(after a deliberate change: DELTA_LINK_BLESS=1)",
        problems.join("\n")
    );
}

#[test]
fn names_convert_for_c() {
    assert_eq!(upper_snake("HelloReply"), "HELLO_REPLY");
    assert_eq!(upper_snake("EStop"), "ESTOP");
    assert_eq!(upper_snake("JointPid"), "JOINT_PID");
}
