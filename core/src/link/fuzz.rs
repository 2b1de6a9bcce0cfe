//! A fixed-seed fuzz loop over about 10⁵ random chunks of a long stream that mixes valid frames,
//! corrupted frames, garbage and stray delimiters.

use proptest::strategy::{Strategy, ValueTree};

use super::LINK_VERSION;
use super::decoder::Decoder;
use super::frame::{DELIMITER, encode};
use super::message::Message;
use super::tests::{any_message, fixed};
use crate::rng::Rng;

/// About 10⁵ chunks of a stream that mixes valid frames, corrupted frames, garbage and stray
/// delimiters, cut at random: the decoder yields only frames that were sent, in order, and every
/// frame sent right after a delimiter.
#[test]
fn fuzz_mixed_stream_in_random_chunks() {
    let mut rng = Rng::new(0x11_4B);
    let mut below = |n: u64| (rng.next_u64() % n) as usize;
    let mut stream = Vec::new();
    let mut sent = Vec::new(); // (message, whether it must arrive)
    let mut seq: u16 = 0;
    let samples = sample_messages();
    while stream.len() < 2_000_000 {
        match below(10) {
            0..=4 => {
                let m = samples[below(samples.len() as u64)];
                let must = stream.last().is_none_or(|&b| b == DELIMITER);
                stream.extend_from_slice(&encode(LINK_VERSION, seq, &m));
                sent.push((seq, m, must));
                seq = seq.wrapping_add(1);
            }
            5 | 6 => {
                let n = 1 + below(64);
                stream.extend((0..n).map(|_| below(256) as u8));
            }
            7 | 8 => {
                let m = samples[below(samples.len() as u64)];
                let mut bad = encode(LINK_VERSION, seq, &m).as_bytes().to_vec();
                // One to three distinct bits (two flips of one bit would restore the frame).
                let mut bits = Vec::new();
                let flips = 1 + below(3);
                while bits.len() < flips {
                    let bit = below(bad.len() as u64 * 8);
                    if !bits.contains(&bit) {
                        bits.push(bit);
                    }
                }
                for bit in bits {
                    bad[bit / 8] ^= 1 << (bit % 8);
                }
                stream.extend_from_slice(&bad);
            }
            _ => stream.push(DELIMITER),
        }
    }
    let mut d = Decoder::new();
    let mut got = Vec::new();
    let mut at = 0;
    let mut chunks = 0;
    while at < stream.len() {
        let n = (1 + below(40)).min(stream.len() - at);
        got.extend(d.feed(&stream[at..at + n]).filter_map(Result::ok));
        at += n;
        chunks += 1;
    }
    assert!(chunks >= 90_000, "{chunks} chunks");
    // Every frame received was sent, in order, with its sequence number.
    let mut next = 0;
    for f in &got {
        let i = sent[next..]
            .iter()
            .position(|(s, m, _)| *s == f.seq && *m == f.message)
            .unwrap_or_else(|| {
                let wire = encode(LINK_VERSION, f.seq, &f.message);
                let at = stream.windows(wire.len()).position(|w| w == wire.as_bytes());
                let sent_as: Vec<_> = sent.iter().filter(|(s, _, _)| *s == f.seq).collect();
                let ctx = at.map(|a| format!("{:02x?}", &stream[a.saturating_sub(30)..(a + wire.len() + 5).min(stream.len())]));
                panic!("received a frame that was not sent: {f:?}, wire {:02x?} at {at:?}, ctx {ctx:?}; sent with that seq: {sent_as:?}; next {next}", wire.as_bytes())
            });
        next += i + 1;
    }
    // Every frame that began right after a delimiter arrived.
    let must: Vec<_> = sent
        .iter()
        .filter(|(_, _, must)| *must)
        .map(|(s, _, _)| *s)
        .collect();
    let got_seqs: std::collections::HashSet<_> = got.iter().map(|f| f.seq).collect();
    let missed = must.iter().filter(|s| !got_seqs.contains(s)).count();
    assert_eq!(
        missed,
        0,
        "{missed} of {} frames after a delimiter were lost",
        must.len()
    );
    let stats = d.stats();
    println!(
        "{chunks} chunks, {} bytes, {} frames sent, {} received, {stats:?}",
        stream.len(),
        sent.len(),
        got.len()
    );
    assert!(
        sent.len() < 65_536,
        "sequence numbers must not wrap within the test"
    );
    assert_eq!(stats.frames, got.len() as u64);
    assert!(
        stats.crc_errors > 0 && stats.framing_errors + stats.oversize > 0,
        "{stats:?}"
    );
    assert_eq!(stats.bytes, stream.len() as u64);
}

/// One message of each type with varied contents.
fn sample_messages() -> Vec<Message> {
    let mut runner = proptest::test_runner::TestRunner::new(fixed(1));
    let strategy = any_message();
    (0..200)
        .map(|_| strategy.new_tree(&mut runner).expect("strategy").current())
        .collect()
}
