//! Bad bytes: truncated files, flipped bits, overwritten ranges, wrong magic, inserted bytes,
//! huge length fields, a foreign MCAP file and a newer format version. Each must give a
//! `RunFile` error naming the file and a byte offset inside it — never a panic, never a
//! silently different log.

use super::common::{root, run_ci, tenon};
use std::collections::BTreeMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use tenon::Error;
use tenon::log::{Logged, read_run_bytes};

const KINDS: [&str; 6] = ["truncate", "flip a bit", "overwrite a range", "wrong magic", "insert bytes", "huge length"];
const PER_KIND: u64 = 200;

/// A small real run file (tiger, `ci`, summary level: chunks, metadata, summary section).
fn original(dir: &Path) -> Vec<u8> {
    let out = dir.join("run");
    run_ci(&root().join("scenarios/tiger.toml"), &out, "summary");
    std::fs::read(out.join("run.mcap")).unwrap()
}

fn corrupt(bytes: &[u8], kind: usize, rng: &mut tenon::rng::Stream) -> Vec<u8> {
    let mut v = bytes.to_vec();
    let at = |rng: &mut tenon::rng::Stream, n: usize| rng.below(n as u32) as usize;
    match kind {
        0 => v.truncate(at(rng, bytes.len())),
        1 => {
            let i = at(rng, v.len());
            v[i] ^= 1 << rng.below(8);
        }
        2 => {
            let i = at(rng, v.len());
            let n = (1 + rng.below(64) as usize).min(v.len() - i);
            for b in &mut v[i..i + n] {
                *b = rng.below(256) as u8;
            }
        }
        3 => {
            let i = at(rng, 8);
            v[i] = v[i].wrapping_add(1 + rng.below(255) as u8);
        }
        4 => {
            let i = at(rng, v.len());
            let extra: Vec<u8> = (0..1 + rng.below(16)).map(|_| rng.below(256) as u8).collect();
            v.splice(i..i, extra);
        }
        _ => {
            let i = at(rng, v.len().saturating_sub(8));
            v[i..i + 8].copy_from_slice(&u64::MAX.to_le_bytes());
        }
    }
    v
}

fn same(a: &[Logged], b: &[Logged]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.topic == y.topic && x.value == y.value)
}

#[test]
fn corrupted_run_files_give_located_errors_and_never_panic() {
    let dir = std::env::temp_dir().join(format!("tenon-corrupt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bytes = original(&dir);
    let path = dir.join("variant.mcap");
    let good = read_run_bytes(&bytes, &path).unwrap().sequence;
    let (mut tried, mut panics) = (0u64, 0u64);
    let mut outcomes: BTreeMap<&str, [u64; 2]> = BTreeMap::new(); // [located error, readable prefix of a cut file]
    for (kind, name) in KINDS.iter().enumerate() {
        for i in 0..PER_KIND {
            let mut rng = tenon::rng::Stream::derive(7, "test", &format!("corrupt/{name}"), i);
            let variant = corrupt(&bytes, kind, &mut rng);
            if variant == bytes {
                continue;
            }
            tried += 1;
            let result = catch_unwind(AssertUnwindSafe(|| read_run_bytes(&variant, &path)));
            let tally = outcomes.entry(name).or_default();
            match result {
                Err(_) => panics += 1,
                Ok(Err(Error::RunFile { file, offset, expected, found })) => {
                    assert_eq!(file, path.display().to_string());
                    assert!(offset <= variant.len() as u64, "{name} {i}: offset {offset} beyond {} bytes", variant.len());
                    assert!(!expected.is_empty() && !found.is_empty());
                    tally[0] += 1;
                }
                Ok(Err(e)) => panic!("{name} {i}: unexpected error kind: {e}"),
                Ok(Ok(log)) => match log.truncated {
                    // A cut file reads as partial: what it has must be a prefix of the original.
                    Some(_) => {
                        assert!(kind == 0, "{name} {i}: only a truncation may read as partial");
                        assert!(same(&log.sequence, &good[..log.sequence.len().min(good.len())]), "{name} {i}: not a prefix");
                        tally[1] += 1;
                    }
                    // Every byte is under a CRC (data section, chunk, summary) or is the magic,
                    // so damage cannot pass as a complete file.
                    None => panic!("{name} {i}: a damaged file read as complete"),
                },
            }
        }
    }
    println!("corrupted variants tried: {tried}; panics: {panics}; outcomes [located error, readable prefix of a cut file]: {outcomes:?}");
    assert_eq!(panics, 0);
    assert!(tried >= 1000, "{tried}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Writes an MCAP file with the mcap crate directly: `metadata` = None for a foreign file.
fn foreign(path: &Path, library: &str, metadata: Option<BTreeMap<String, String>>) {
    let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut w = mcap::WriteOptions::new().library(library).compression(None).create(file).unwrap();
    let channel = w.add_channel(0, "/chatter", "json", &BTreeMap::new()).unwrap();
    let header = mcap::records::MessageHeader { channel_id: channel, sequence: 0, log_time: 0, publish_time: 0 };
    w.write_to_known_channel(&header, b"{\"hello\":1}").unwrap();
    if let Some(fields) = metadata {
        w.write_metadata(&mcap::records::Metadata { name: "tenon.run".into(), metadata: fields }).unwrap();
    }
    w.finish().unwrap();
}

#[test]
fn the_cli_names_file_offset_and_expectation_and_exits_2() {
    let dir = std::env::temp_dir().join(format!("tenon-badfiles-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bytes = original(&dir);

    // Cut inside the last chunk (the run digest and /run/summary): every stage before it, the
    // trees included, is whole on disk, as it is when a run is killed after its last flush.
    let chunks = mcap::Summary::read(&bytes).unwrap().expect("a summary").chunk_indexes;
    let last = chunks.last().expect("chunks");
    let cut_at = (last.chunk_start_offset + last.chunk_length / 2) as usize;
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..cut_at]).unwrap();
    let (code, _, err) = tenon(&["report", cut.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("cut.mcap: at byte") && err.contains("tenon recover"), "{err}");
    // `tenon tree` reads partial files on purpose (a killed run's trees), and says so.
    let (code, _, err) = tenon(&["tree", cut.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("cut.mcap is partial (it stops at byte"), "{err}");
    // A cut run.mcap (not only a `.part`) replays as verified-but-incomplete, exit 4, and so does
    // the file `tenon recover` makes of it: missing records are not a divergence.
    let recovered = dir.join("recovered-cut.mcap");
    let (code, _, err) = tenon(&["recover", cut.to_str().unwrap(), "-o", recovered.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    for file in [&cut, &recovered] {
        let (code, _, err) = tenon(&["replay", file.to_str().unwrap()]);
        assert_eq!(code, 4, "{}: {err}", file.display());
        assert!(err.contains("verified, but incomplete"), "{err}");
    }

    let magic = dir.join("magic.mcap");
    let mut b = bytes.clone();
    b[1] = b'X';
    std::fs::write(&magic, &b).unwrap();
    let (code, _, err) = tenon(&["report", magic.to_str().unwrap()]);
    assert_eq!(
        (code, err.trim()),
        (
            2,
            format!("error: {}: at byte 0: expected the MCAP magic bytes 89 4D 43 41 50 30 0D 0A, found other bytes", magic.display())
                .as_str()
        )
    );

    let flipped = dir.join("flipped.mcap");
    let mut b = bytes.clone();
    let mid = b.len() / 2;
    b[mid] ^= 0x10;
    std::fs::write(&flipped, &b).unwrap();
    let (code, _, err) = tenon(&["tree", flipped.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("CRC"), "{err}");

    let other = dir.join("other.mcap");
    foreign(&other, "some-robot-logger 2.0", None);
    let (code, _, err) = tenon(&["tree", other.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("written by `some-robot-logger 2.0` (not a tenon run)"), "{err}");

    let newer = dir.join("newer.mcap");
    let fields = BTreeMap::from([("format_version".to_string(), "99".to_string())]);
    foreign(&newer, "tenon 9.0.0", Some(fields));
    let (code, _, err) = tenon(&["tree", newer.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("format_version 99: written by a newer tenon"), "{err}");
    // `tenon recover` refuses what every other command refuses: a foreign or a newer file.
    for (file, says) in [(&other, "not a tenon run"), (&newer, "written by a newer tenon")] {
        let saved = dir.join("recovered.mcap");
        let (code, _, err) = tenon(&["recover", file.to_str().unwrap(), "-o", saved.to_str().unwrap()]);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains(says) && !saved.exists(), "{err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_damaged_logged_scenario_names_the_run_file() {
    // A cut file has no data-section CRC yet, so a changed byte in its metadata reads; the
    // scenario it no longer holds must still be an error that names the file.
    let dir = std::env::temp_dir().join(format!("tenon-badmeta-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bytes = original(&dir);
    let find = |what: &[u8]| bytes.windows(what.len()).position(|w| w == what).unwrap();
    for (label, from, to, says) in [
        ("key", &b"scenario_toml"[..], &b"scenario_tomX"[..], "the run has no scenario_toml metadata".to_string()),
        ("text", b"name = \"tiger\"", b"name : \"tiger\"", "metadata scenario_toml:1:".to_string()),
    ] {
        let mut cut = bytes[..bytes.len() / 2].to_vec();
        let at = find(from);
        cut[at..at + to.len()].copy_from_slice(to);
        let file = dir.join(format!("{label}.mcap"));
        std::fs::write(&file, &cut).unwrap();
        let (code, _, err) = tenon(&["tree", file.to_str().unwrap()]);
        assert_eq!(code, 2, "{label}: {err}");
        assert!(err.contains(&format!("{}: {says}", file.display())), "{label}: {err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
