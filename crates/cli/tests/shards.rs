//! `lumis render --shard K/N`, `lumis merge` and `lumis render --resume`,
//! end to end: merged shards equal the single-machine render (up to float
//! rounding), and every kind of bad input is a clean error that overwrites
//! nothing. Renders are tiny (24 px, a few spp).

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

use lumis_cli::partial::{PassSet, read_partial_exr, write_partial_exr};

const BIN: &str = env!("CARGO_BIN_EXE_lumis");

fn scene(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenes")
        .join(name)
        .to_str()
        .unwrap()
        .to_owned()
}

fn lumis(args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .stdin(Stdio::null())
        .output()
        .expect("cannot run the lumis binary")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Asserts the exit status and that nothing looks like a panic.
#[track_caller]
fn expect_code(o: &Output, code: i32) -> String {
    let err = stderr(o);
    assert_eq!(
        o.status.code(),
        Some(code),
        "expected exit {code}, got {:?}\nstderr:\n{err}",
        o.status
    );
    assert!(
        !err.contains("panicked") && !err.contains("internal error"),
        "panic reached the user:\n{err}"
    );
    err
}

struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> TempDir {
        let d = std::env::temp_dir().join(format!("lumis-shards-{tag}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        TempDir(d)
    }
    fn s(&self, name: &str) -> String {
        self.0.join(name).to_str().unwrap().to_owned()
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.0);
    }
}

const CORNELL: &str = "cornell-small-light.gltf";
/// Small, shallow renders: what matters is which samples are summed.
const COMMON: [&str; 6] = [
    "--width",
    "24",
    "--max-depth",
    "4",
    "--quiet",
    "--integrator=mis",
];

/// `lumis render` of the Cornell scene with the common settings plus `extra`.
fn render(out: &str, extra: &[&str]) -> Output {
    let sc = scene(CORNELL);
    let mut args = vec!["render", sc.as_str(), "-o", out];
    args.extend(COMMON);
    args.extend(extra);
    lumis(&args)
}

/// Largest relative difference between two images, per channel (floored at
/// 1e-3 for dark pixels).
fn max_rel_diff(a: &str, b: &str) -> f64 {
    let (a, b) = (
        lumis_cli::read_exr(Path::new(a)).unwrap(),
        lumis_cli::read_exr(Path::new(b)).unwrap(),
    );
    assert_eq!((a.width, a.height), (b.width, b.height));
    let mut worst = 0.0f64;
    for (p, q) in a.pixels.iter().zip(&b.pixels) {
        for c in 0..3 {
            let (x, y) = (p[c] as f64, q[c] as f64);
            worst = worst.max((x - y).abs() / y.abs().max(1e-3));
        }
    }
    worst
}

/// Float rounding only: one f32 rounding per part plus f64 sums.
const ROUNDING: f64 = 1e-5;

#[test]
fn merged_shards_equal_the_single_machine_render() {
    let t = TempDir::new("merge");
    let spp = "7"; // not a multiple of 3 or 4
    let whole = t.s("whole.exr");
    expect_code(&render(&whole, &["--spp", spp]), 0);
    let w = read_partial_exr(Path::new(&whole)).unwrap();
    assert_eq!(w.passes, PassSet::range(0, 7));
    for n in [1u32, 3, 4] {
        let mut parts = Vec::new();
        for k in 0..n {
            let part = t.s(&format!("n{n}-part{k}.exr"));
            // Thread counts differ between shards: the image must not care.
            let threads = (1 + k % 2).to_string();
            let shard = format!("{k}/{n}");
            expect_code(
                &render(
                    &part,
                    &["--spp", spp, "--shard", &shard, "--threads", &threads],
                ),
                0,
            );
            let p = read_partial_exr(Path::new(&part)).unwrap();
            let expected: Vec<u64> = (u64::from(k)..7).step_by(n as usize).collect();
            assert_eq!(p.passes, PassSet::from_indices(expected).unwrap());
            parts.push(part);
        }
        let merged = t.s(&format!("merged{n}.exr"));
        let mut args = vec!["merge", "--quiet", "-o", merged.as_str()];
        // Any order of the parts.
        args.extend(parts.iter().rev().map(String::as_str));
        expect_code(&lumis(&args), 0);
        let m = read_partial_exr(Path::new(&merged)).unwrap();
        assert_eq!(m.passes, PassSet::range(0, 7), "N = {n}");
        assert_eq!(m.provenance, w.provenance, "N = {n}");
        let d = max_rel_diff(&merged, &whole);
        assert!(
            d < ROUNDING,
            "N = {n}: merged differs from the whole render by {d}"
        );
    }
    // PNG output of a merge, with exposure.
    let png = t.s("merged.png");
    let m3 = t.s("merged3.exr");
    expect_code(&lumis(&["merge", "-o", &png, "--exposure", "1", &m3]), 0);
    assert!(fs::metadata(&png).unwrap().len() > 0);
    // The test can fail: a render with one pass less is not within rounding.
    let six = t.s("six.exr");
    expect_code(&render(&six, &["--spp", "6"]), 0);
    assert!(max_rel_diff(&six, &whole) > 100.0 * ROUNDING);
}

#[test]
fn resume_adds_the_missing_passes() {
    let t = TempDir::new("resume");
    let whole = t.s("whole.exr");
    expect_code(&render(&whole, &["--spp", "7"]), 0);
    let f = t.s("r.exr");
    expect_code(&render(&f, &["--spp", "3"]), 0);
    // Written back to the same file: 3 + 4 passes.
    let sc = scene(CORNELL);
    let mut args = vec!["render", sc.as_str(), "--resume", f.as_str(), "--spp", "7"];
    args.extend(COMMON);
    expect_code(&lumis(&args), 0);
    let r = read_partial_exr(Path::new(&f)).unwrap();
    assert_eq!(r.passes, PassSet::range(0, 7));
    assert!(max_rel_diff(&f, &whole) < ROUNDING);
    // Nothing left to render: the file stays as it is.
    let before = fs::read(&f).unwrap();
    expect_code(&lumis(&args), 0);
    assert_eq!(fs::read(&f).unwrap(), before);
    // A shard resumed to -o another file; the shard file itself is untouched.
    let s = t.s("s.exr");
    expect_code(&render(&s, &["--spp", "3", "--shard", "1/2"]), 0);
    let s_before = fs::read(&s).unwrap();
    let s2 = t.s("s2.exr");
    let mut args = vec![
        "render",
        sc.as_str(),
        "--resume",
        s.as_str(),
        "--spp",
        "7",
        "--shard",
        "1/2",
        "-o",
        s2.as_str(),
    ];
    args.extend(COMMON);
    expect_code(&lumis(&args), 0);
    assert_eq!(fs::read(&s).unwrap(), s_before);
    let r = read_partial_exr(Path::new(&s2)).unwrap();
    assert_eq!(r.passes, PassSet::from_indices([1, 3, 5]).unwrap());
    // A time budget adds at least one pass, the next one missing.
    let mut args = vec![
        "render",
        sc.as_str(),
        "--resume",
        s2.as_str(),
        "--time",
        "0.001",
        "--shard",
        "1/2",
    ];
    args.extend(COMMON);
    expect_code(&lumis(&args), 0);
    let r = read_partial_exr(Path::new(&s2)).unwrap();
    assert!(r.passes.contains(7) && !r.passes.contains(0) && r.passes.len() >= 4);
}

/// Runs `args`, expects `code`, a message containing each of `needles`, and
/// `guarded` unchanged.
#[track_caller]
fn expect_refused(args: &[&str], code: i32, needles: &[&str], guarded: &str) {
    let before = fs::read(guarded).unwrap();
    let err = expect_code(&lumis(args), code);
    for n in needles {
        assert!(err.contains(n), "expected {n:?} in:\n{err}");
    }
    assert_eq!(
        fs::read(guarded).unwrap(),
        before,
        "{guarded} was overwritten"
    );
}

#[test]
fn bad_parts_are_refused_and_nothing_is_overwritten() {
    let t = TempDir::new("bad");
    let out = t.s("out.exr");
    fs::write(&out, b"precious").unwrap();
    let (p0, p1) = (t.s("p0.exr"), t.s("p1.exr"));
    expect_code(&render(&p0, &["--spp", "2", "--shard", "0/2"]), 0);
    expect_code(&render(&p1, &["--spp", "2", "--shard", "1/2"]), 0);
    expect_code(&lumis(&["merge", "-q", "-o", &t.s("ok.exr"), &p0, &p1]), 0);

    // Another scene (same size and settings).
    let other = t.s("other.exr");
    let sc = scene("default.gltf");
    let mut args = vec![
        "render",
        sc.as_str(),
        "-o",
        other.as_str(),
        "--spp",
        "2",
        "--shard",
        "1/2",
        "--height",
        "24",
    ];
    args.extend(COMMON);
    expect_code(&lumis(&args), 0);
    expect_refused(
        &["merge", "-o", &out, &p0, &other],
        1,
        &[&other, "different scene", &p0],
        &out,
    );

    // Other settings: the message names the setting.
    let seed = t.s("seed.exr");
    expect_code(
        &render(&seed, &["--spp", "2", "--shard", "1/2", "--seed", "5"]),
        0,
    );
    expect_refused(
        &["merge", "-o", &out, &p0, &seed],
        1,
        &[&seed, "different settings", "seed: 5"],
        &out,
    );
    // A camera override.
    let fov = t.s("fov.exr");
    expect_code(
        &render(&fov, &["--spp", "2", "--shard", "1/2", "--fov", "30"]),
        0,
    );
    expect_refused(&["merge", "-o", &out, &p0, &fov], 1, &[&fov, "yfov"], &out);

    // Another lumis version.
    let old = t.s("old.exr");
    let mut p = read_partial_exr(Path::new(&p1)).unwrap();
    p.provenance.version = "0.0.1".into();
    write_partial_exr(Path::new(&old), &p).unwrap();
    expect_refused(
        &["merge", "-o", &out, &p0, &old],
        1,
        &[&old, "lumis 0.0.1"],
        &out,
    );

    // Overlapping passes.
    let q = t.s("q.exr");
    expect_code(&render(&q, &["--spp", "6", "--shard", "1/5"]), 0);
    expect_refused(
        &["merge", "-o", &out, &p0, &p1, &q],
        1,
        &[&q, "pass 1 is also in", &p1],
        &out,
    );
    expect_refused(&["merge", "-o", &out, &p0, &p0], 1, &["pass 0"], &out);

    // A truncated part.
    let cut = t.s("cut.exr");
    let bytes = fs::read(&p1).unwrap();
    fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    expect_refused(&["merge", "-o", &out, &p0, &cut], 1, &[&cut], &out);
    let header_only = t.s("header.exr");
    fs::write(&header_only, &bytes[..40]).unwrap();
    expect_refused(
        &["merge", "-o", &out, &header_only],
        1,
        &[&header_only],
        &out,
    );

    // An EXR that lumis did not write (no provenance), and not an EXR at all.
    let plain = t.s("plain.exr");
    let img = lumis_cli::read_exr(Path::new(&p0)).unwrap();
    lumis_cli::write_exr(Path::new(&plain), &img).unwrap();
    expect_refused(
        &["merge", "-o", &out, &plain, &p1],
        1,
        &[&plain, "not a lumis render"],
        &out,
    );
    let text = t.s("text.exr");
    fs::write(&text, b"not an image").unwrap();
    expect_refused(&["merge", "-o", &out, &p0, &text], 1, &[&text], &out);
    expect_refused(
        &["merge", "-o", &out, &p0, &t.s("missing.exr")],
        1,
        &["missing.exr"],
        &out,
    );

    // Bad shards and flags: usage errors (exit 2).
    for s in ["3/2", "0/0", "2/2", "x"] {
        expect_refused(
            &["render", &scene(CORNELL), "--shard", s, "-o", &out],
            2,
            &["--shard"],
            &out,
        );
    }
    expect_refused(
        &[
            "render",
            &scene(CORNELL),
            "--shard",
            "0/2",
            "-o",
            &t.s("x.png"),
        ],
        2,
        &[".exr"],
        &out,
    );
    expect_refused(
        &[
            "render",
            &scene(CORNELL),
            "--spp",
            "2",
            "--shard",
            "3/4",
            "-o",
            &out,
        ],
        2,
        &["3/4"],
        &out,
    );
    expect_refused(&["merge", "-o", &out], 2, &["PART"], &out);

    // --resume against other settings or a bad file: exit 1, file untouched.
    let sc = scene(CORNELL);
    let mut args = vec![
        "render",
        sc.as_str(),
        "--resume",
        p0.as_str(),
        "--spp",
        "4",
        "--shard",
        "0/2",
        "--seed",
        "9",
    ];
    args.extend(COMMON);
    expect_refused(&args, 1, &[&p0, "different settings"], &p0);
    let mut args = vec![
        "render",
        sc.as_str(),
        "--resume",
        cut.as_str(),
        "--spp",
        "4",
    ];
    args.extend(COMMON);
    expect_refused(&args, 1, &[&cut], &cut);
}
