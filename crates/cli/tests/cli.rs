//! End-to-end tests of the `lumis` binary: every subcommand, every class of
//! bad input (clean message, exit 1 or 2, never a panic), Ctrl-C, statistics,
//! and EXR round trips. Renders are tiny (32 px, 1–2 spp) to keep this fast.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

use serde_json::Value;

const BIN: &str = env!("CARGO_BIN_EXE_lumis");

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

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Asserts the exit status and that nothing looks like a panic.
#[track_caller]
fn expect_code(o: &Output, code: i32) {
    let err = stderr(o);
    assert_eq!(
        o.status.code(),
        Some(code),
        "expected exit {code}, got {:?}\nstdout:\n{}\nstderr:\n{err}",
        o.status,
        stdout(o)
    );
    assert!(
        !err.contains("panicked")
            && !err.contains("internal error")
            && !err.contains("RUST_BACKTRACE"),
        "panic reached the user:\n{err}"
    );
}

/// A fresh temporary directory, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> TempDir {
        let d = std::env::temp_dir().join(format!(
            "lumis-cli-test-{tag}-{}-{:?}",
            std::process::id(),
            std::thread::current().id()
        ));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        TempDir(d)
    }
    fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
    fn s(&self, name: &str) -> String {
        self.path(name).to_str().unwrap().to_owned()
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.0);
    }
}

/// A back wall (z = −1), a floor (y = −1) and a 0.6×0.6 emissive square
/// (Ke = 10) in front of the wall: a lit scene without a camera (auto-framed).
const OBJ: &str = "\
mtllib scene.mtl
o wall
v -1 -1 -1
v 1 -1 -1
v 1 1 -1
v -1 1 -1
usemtl white
f 1 2 3
f 1 3 4
o floor
v -1 -1 -1
v 1 -1 -1
v 1 -1 1
v -1 -1 1
f 5 8 7
f 5 7 6
o light
v -0.3 0.9 -0.3
v 0.3 0.9 -0.3
v 0.3 0.9 0.3
v -0.3 0.9 0.3
usemtl light
f 9 12 11
f 9 11 10
";

const MTL: &str = "\
newmtl white
Kd 0.8 0.8 0.8
newmtl light
Kd 0 0 0
Ke 10 10 10
";

fn write_obj_scene(dir: &TempDir) -> String {
    fs::write(dir.path("scene.obj"), OBJ).unwrap();
    fs::write(dir.path("scene.mtl"), MTL).unwrap();
    dir.s("scene.obj")
}

/// Standard base64 with padding (RFC 4648), as glTF data URIs carry it.
fn base64(data: &[u8]) -> String {
    use base64::Engine as _;
    base64::engine::general_purpose::STANDARD.encode(data)
}

/// A glTF with a grey wall quad, an emissive quad in front of it and a
/// camera (aspect ratio 2, looking down −Z from z = 3), buffers in a data URI.
fn write_gltf_scene(dir: &TempDir) -> String {
    let positions: [[f32; 3]; 8] = [
        [-1.0, -1.0, -1.0],
        [1.0, -1.0, -1.0],
        [1.0, 1.0, -1.0],
        [-1.0, 1.0, -1.0],
        [-0.3, -0.3, 0.0],
        [0.3, -0.3, 0.0],
        [0.3, 0.3, 0.0],
        [-0.3, 0.3, 0.0],
    ];
    let indices: [u16; 6] = [0, 1, 2, 0, 2, 3];
    let mut buf = Vec::new();
    for p in positions {
        for c in p {
            buf.extend_from_slice(&c.to_le_bytes());
        }
    }
    for i in indices {
        buf.extend_from_slice(&i.to_le_bytes());
    }
    let json = format!(
        r#"{{
  "asset": {{"version": "2.0"}},
  "scene": 0,
  "scenes": [{{"nodes": [0, 1, 2]}}],
  "nodes": [
    {{"mesh": 0, "name": "wall"}},
    {{"mesh": 1, "name": "light"}},
    {{"camera": 0, "name": "cam", "translation": [0, 0, 3]}}
  ],
  "cameras": [{{"type": "perspective", "perspective": {{"yfov": 0.8, "aspectRatio": 2.0, "znear": 0.1}}}}],
  "meshes": [
    {{"primitives": [{{"attributes": {{"POSITION": 0}}, "indices": 2, "material": 0}}]}},
    {{"primitives": [{{"attributes": {{"POSITION": 1}}, "indices": 2, "material": 1}}]}}
  ],
  "materials": [
    {{"name": "grey", "pbrMetallicRoughness": {{"baseColorFactor": [0.7, 0.7, 0.7, 1], "metallicFactor": 0}}}},
    {{"name": "emitter", "emissiveFactor": [1, 1, 1], "extensions": {{"KHR_materials_emissive_strength": {{"emissiveStrength": 5}}}}}}
  ],
  "extensionsUsed": ["KHR_materials_emissive_strength"],
  "accessors": [
    {{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [-1, -1, -1], "max": [1, 1, -1]}},
    {{"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3", "min": [-0.3, -0.3, 0], "max": [0.3, 0.3, 0]}},
    {{"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"}}
  ],
  "bufferViews": [
    {{"buffer": 0, "byteOffset": 0, "byteLength": 48}},
    {{"buffer": 0, "byteOffset": 48, "byteLength": 48}},
    {{"buffer": 0, "byteOffset": 96, "byteLength": 12}}
  ],
  "buffers": [{{"byteLength": {}, "uri": "data:application/octet-stream;base64,{}"}}]
}}"#,
        buf.len(),
        base64(&buf)
    );
    fs::write(dir.path("scene.gltf"), json).unwrap();
    dir.s("scene.gltf")
}

fn read_json(path: &Path) -> Value {
    serde_json::from_str(&fs::read_to_string(path).unwrap()).unwrap()
}

const TINY: [&str; 4] = ["--width", "32", "--spp", "2"];

fn render(scene: &str, out: &str, extra: &[&str]) -> Output {
    let mut args = vec!["render", scene, "-o", out, "--quiet"];
    args.extend_from_slice(extra);
    lumis(&args)
}

// ---------------------------------------------------------------- help

#[test]
fn help_for_every_subcommand_has_examples() {
    for args in [
        vec!["--help"],
        vec!["render", "--help"],
        vec!["info", "--help"],
        vec!["diff", "--help"],
        vec!["help", "render"],
    ] {
        let o = lumis(&args);
        expect_code(&o, 0);
        assert!(stdout(&o).contains("Examples:"), "{args:?}: {}", stdout(&o));
    }
    let o = lumis(&["render", "--help"]);
    let h = stdout(&o);
    for flag in [
        "--integrator",
        "--spp",
        "--time",
        "--ray-budget",
        "--width",
        "--height",
        "--max-depth",
        "--seed",
        "--threads",
        "--camera",
        "--look-from",
        "--look-at",
        "--up",
        "--fov",
        "--exposure",
        "--stats-json",
        "--quiet",
        "Russian roulette",
    ] {
        assert!(h.contains(flag), "render --help lacks {flag}");
    }
    expect_code(&lumis(&["--version"]), 0);
}

#[test]
fn no_subcommand_is_a_usage_error() {
    expect_code(&lumis(&[]), 2);
    expect_code(&lumis(&["paint", "x.gltf"]), 2);
}

// ---------------------------------------------------------------- render

#[test]
fn render_obj_to_png() {
    let d = TempDir::new("obj-png");
    let scene = write_obj_scene(&d);
    let out = d.s("out.png");
    let o = lumis(&["render", &scene, "-o", &out, "--width", "32", "--spp", "2"]);
    expect_code(&o, 0);
    // The one-line summary names the output.
    assert!(stderr(&o).contains("out.png"), "{}", stderr(&o));
    let img = image::open(&out).unwrap().to_rgb8();
    // No camera aspect in an OBJ: square.
    assert_eq!(img.dimensions(), (32, 32));
    assert!(
        img.pixels().any(|p| p.0 != [0, 0, 0]),
        "the lit scene rendered black"
    );
    // Nothing else (no temporary file) is left beside the output.
    let mut names: Vec<_> = fs::read_dir(&d.0)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(names, ["out.png", "scene.mtl", "scene.obj"]);
}

#[test]
fn scene_without_emitters_renders_black_with_a_warning() {
    let d = TempDir::new("dark");
    fs::write(d.path("dark.obj"), OBJ.replace("usemtl light\n", "")).unwrap();
    fs::write(d.path("scene.mtl"), MTL).unwrap();
    let out = d.s("dark.exr");
    let o = lumis(&[
        "render",
        &d.s("dark.obj"),
        "-o",
        &out,
        "--width",
        "8",
        "--spp",
        "1",
    ]);
    expect_code(&o, 0);
    assert!(stderr(&o).contains("no emitter"), "{}", stderr(&o));
    let img = lumis_cli::read_exr(Path::new(&out)).unwrap();
    assert!(img.pixels.iter().all(|p| *p == glam::Vec3::ZERO));
    // --quiet silences warnings.
    let o = render(&d.s("dark.obj"), &out, &["--width", "8", "--spp", "1"]);
    expect_code(&o, 0);
    assert!(o.stderr.is_empty(), "{}", stderr(&o));
}

#[test]
fn quiet_render_prints_nothing() {
    let d = TempDir::new("quiet");
    let scene = write_obj_scene(&d);
    let o = render(&scene, &d.s("q.png"), &TINY);
    expect_code(&o, 0);
    assert!(o.stderr.is_empty(), "{}", stderr(&o));
    assert!(o.stdout.is_empty());
}

#[test]
fn gltf_height_follows_camera_aspect_and_flags_win() {
    let d = TempDir::new("gltf");
    let scene = write_gltf_scene(&d);
    let out = d.s("g.png");
    expect_code(&render(&scene, &out, &TINY), 0);
    assert_eq!(image::open(&out).unwrap().to_rgb8().dimensions(), (32, 16));
    expect_code(
        &render(
            &scene,
            &out,
            &["--width", "20", "--height", "24", "--spp", "1"],
        ),
        0,
    );
    assert_eq!(image::open(&out).unwrap().to_rgb8().dimensions(), (20, 24));
    // Only the height: the width follows the aspect ratio.
    expect_code(&render(&scene, &out, &["--height", "10", "--spp", "1"]), 0);
    assert_eq!(image::open(&out).unwrap().to_rgb8().dimensions(), (20, 10));
}

#[test]
fn every_integrator_renders() {
    let d = TempDir::new("integrators");
    let scene = write_obj_scene(&d);
    for i in ["bsdf", "nee", "mis"] {
        let stats = d.s(&format!("{i}.json"));
        let o = render(
            &scene,
            &d.s(&format!("{i}.exr")),
            &[
                "--integrator",
                i,
                "--width",
                "16",
                "--spp",
                "1",
                "--stats-json",
                &stats,
            ],
        );
        expect_code(&o, 0);
        assert_eq!(read_json(Path::new(&stats))["integrator"], i);
    }
    expect_code(&render(&scene, &d.s("x.png"), &["--integrator", "bdpt"]), 2);
}

#[test]
fn stats_json_has_the_documented_keys() {
    let d = TempDir::new("stats");
    let scene = write_obj_scene(&d);
    let stats = d.path("stats.json");
    let o = render(
        &scene,
        &d.s("s.exr"),
        &[
            "--width",
            "32",
            "--height",
            "24",
            "--spp",
            "3",
            "--seed",
            "7",
            "--threads",
            "2",
            "--max-depth",
            "5",
            "--stats-json",
            stats.to_str().unwrap(),
        ],
    );
    expect_code(&o, 0);
    let v = read_json(&stats);
    for key in [
        "integrator",
        "width",
        "height",
        "spp",
        "seconds",
        "load_seconds",
        "rays_camera",
        "rays_extension",
        "rays_shadow",
        "rays_total",
        "mrays_per_s",
        "seed",
        "threads",
        "scene",
    ] {
        assert!(v.get(key).is_some(), "stats JSON lacks {key}: {v}");
    }
    assert_eq!(v["integrator"], "mis");
    assert_eq!(v["width"], 32);
    assert_eq!(v["height"], 24);
    assert_eq!(v["spp"], 3);
    assert_eq!(v["seed"], 7);
    assert_eq!(v["threads"], 2);
    assert_eq!(v["max_depth"], 5);
    assert_eq!(v["rr_depth"], 3);
    assert_eq!(v["rr_threshold"], 0.5);
    assert_eq!(v["scene"], scene.as_str());
    assert_eq!(v["interrupted"], false);
    assert_eq!(v["rays_camera"], 32 * 24 * 3);
    let total = v["rays_camera"].as_u64().unwrap()
        + v["rays_extension"].as_u64().unwrap()
        + v["rays_shadow"].as_u64().unwrap();
    assert_eq!(v["rays_total"].as_u64().unwrap(), total);
    assert!(v["seconds"].as_f64().unwrap() >= 0.0);
    assert!(v["load_seconds"].as_f64().unwrap() >= 0.0);
    assert!(v["mrays_per_s"].as_f64().unwrap() >= 0.0);
}

#[test]
fn ray_budget_and_time_budget() {
    let d = TempDir::new("budgets");
    let scene = write_obj_scene(&d);
    let stats = d.path("rb.json");
    let o = render(
        &scene,
        &d.s("rb.png"),
        &[
            "--width",
            "16",
            "--ray-budget",
            "6",
            "--stats-json",
            stats.to_str().unwrap(),
        ],
    );
    expect_code(&o, 0);
    let v = read_json(&stats);
    let per_pixel = v["rays_total"].as_f64().unwrap() / 256.0;
    assert!(per_pixel >= 6.0, "{per_pixel} rays per pixel");
    // Ends on the first pass that reaches the budget.
    let spp = v["spp"].as_f64().unwrap();
    assert!(per_pixel * (spp - 1.0) / spp < 6.0 + 1e-9 || spp == 1.0);

    let stats = d.path("t.json");
    let o = render(
        &scene,
        &d.s("t.png"),
        &[
            "--width",
            "16",
            "--time",
            "0.2",
            "--stats-json",
            stats.to_str().unwrap(),
        ],
    );
    expect_code(&o, 0);
    let v = read_json(&stats);
    assert!(v["spp"].as_u64().unwrap() >= 1);
    assert!(v["seconds"].as_f64().unwrap() >= 0.2);
}

/// `--rr-depth` and `--rr-threshold` change the image (where roulette
/// starts, and which throughput it spares), and roulette from the first hit
/// with a depth cap of 1 cannot: paths of one segment never reach a
/// roulette.
#[test]
fn rr_depth_is_where_roulette_starts() {
    let d = TempDir::new("rr_depth");
    let scene = write_obj_scene(&d);
    let run = |name: &str, extra: &[&str]| {
        let out = d.s(name);
        let mut args = vec!["--width", "24", "--spp", "4", "--max-depth", "6"];
        args.extend_from_slice(extra);
        expect_code(&render(&scene, &out, &args), 0);
        lumis_cli::read_exr(Path::new(&out)).unwrap()
    };
    let default = run("default.exr", &[]);
    let explicit = run(
        "explicit.exr",
        &["--rr-depth", "3", "--rr-threshold", "0.5"],
    );
    // The classic rule from the first and from the third vertex.
    let classic_one = run("c1.exr", &["--rr-depth", "1", "--rr-threshold", "1"]);
    let classic_three = run("c3.exr", &["--rr-depth", "3", "--rr-threshold", "1"]);
    let late = run("late.exr", &["--rr-depth", "6"]);
    assert_eq!(lumis_cli::diff(&default, &explicit).unwrap().mse, 0.0);
    assert!(lumis_cli::diff(&classic_one, &classic_three).unwrap().mse > 0.0);
    assert!(lumis_cli::diff(&default, &classic_three).unwrap().mse > 0.0);
    assert!(lumis_cli::diff(&default, &late).unwrap().mse > 0.0);
    let direct = |name: &str, rr: &str| {
        let out = d.s(name);
        let args = [
            "--width",
            "24",
            "--spp",
            "4",
            "--max-depth",
            "1",
            "--rr-depth",
            rr,
        ];
        expect_code(&render(&scene, &out, &args), 0);
        lumis_cli::read_exr(Path::new(&out)).unwrap()
    };
    let (a, b) = (direct("d1.exr", "1"), direct("d5.exr", "5"));
    assert_eq!(lumis_cli::diff(&a, &b).unwrap().mse, 0.0);
}

#[test]
fn exr_round_trips_through_diff() {
    let d = TempDir::new("diff");
    let scene = write_obj_scene(&d);
    let a = d.s("a.exr");
    let b = d.s("b.exr");
    expect_code(&render(&scene, &a, &TINY), 0);
    expect_code(
        &render(&scene, &b, &["--width", "32", "--spp", "2", "--seed", "1"]),
        0,
    );

    let o = lumis(&["diff", &a, &a, "--json"]);
    expect_code(&o, 0);
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    for key in ["mse", "rel_mse", "mean_abs", "max_abs", "non_finite"] {
        assert_eq!(
            v[key].as_f64(),
            Some(0.0),
            "{key} of an image with itself: {v}"
        );
    }

    let o = lumis(&["diff", &a, &b, "--json"]);
    expect_code(&o, 0);
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert!(
        v["mse"].as_f64().unwrap() > 0.0,
        "different seeds gave the same image"
    );
    assert!(v["rel_mse"].as_f64().unwrap() > 0.0);
    assert!(v["max_abs"].as_f64().unwrap() >= v["mean_abs"].as_f64().unwrap());

    // The text form names every metric.
    let o = lumis(&["diff", &a, &b]);
    expect_code(&o, 0);
    let t = stdout(&o);
    for m in ["MSE", "relMSE", "mean abs", "max abs", "non-finite"] {
        assert!(t.contains(m), "{t}");
    }

    // And it matches the library.
    let ia = lumis_cli::read_exr(Path::new(&a)).unwrap();
    let ib = lumis_cli::read_exr(Path::new(&b)).unwrap();
    let s = lumis_cli::diff(&ia, &ib).unwrap();
    assert!(
        (s.mse - v_get(&lumis(&["diff", &a, &b, "--json"]), "mse")).abs() <= 1e-12 * s.mse.max(1.0)
    );
}

fn v_get(o: &Output, key: &str) -> f64 {
    let v: Value = serde_json::from_str(&stdout(o)).unwrap();
    v[key].as_f64().unwrap()
}

#[test]
fn same_seed_same_image_for_any_thread_count() {
    let d = TempDir::new("determinism");
    let scene = write_obj_scene(&d);
    let a = d.s("t1.exr");
    let b = d.s("t2.exr");
    expect_code(
        &render(
            &scene,
            &a,
            &["--width", "32", "--spp", "2", "--threads", "1"],
        ),
        0,
    );
    expect_code(
        &render(
            &scene,
            &b,
            &["--width", "32", "--spp", "2", "--threads", "2"],
        ),
        0,
    );
    let o = lumis(&["diff", &a, &b, "--json"]);
    expect_code(&o, 0);
    assert_eq!(v_get(&o, "max_abs"), 0.0);
}

#[test]
fn png_is_srgb_of_the_exr_after_exposure() {
    let d = TempDir::new("exposure");
    let scene = write_obj_scene(&d);
    let exr = d.s("e.exr");
    let png = d.s("e.png");
    expect_code(
        &render(
            &scene,
            &exr,
            &["--width", "16", "--spp", "1", "--exposure", "1.5"],
        ),
        0,
    );
    expect_code(
        &render(
            &scene,
            &png,
            &["--width", "16", "--spp", "1", "--exposure", "1.5"],
        ),
        0,
    );
    let linear = lumis_cli::read_exr(Path::new(&exr)).unwrap();
    let bytes = image::open(&png).unwrap().to_rgb8().into_raw();
    assert_eq!(bytes, lumis_cli::to_srgb8(&linear, 1.5));
    // Negative exposures parse too.
    expect_code(
        &render(
            &scene,
            &png,
            &["--width", "8", "--spp", "1", "--exposure", "-2"],
        ),
        0,
    );
}

#[test]
fn camera_overrides() {
    let d = TempDir::new("camera");
    let scene = write_obj_scene(&d);
    let a = d.s("a.exr");
    let b = d.s("b.exr");
    let o = render(
        &scene,
        &a,
        &[
            "--width",
            "16",
            "--spp",
            "1",
            "--look-from",
            "0,0.5,3",
            "--look-at",
            "0,-0.5,-1",
            "--up",
            "0,1,0",
            "--fov",
            "50",
        ],
    );
    expect_code(&o, 0);
    expect_code(&render(&scene, &b, &["--width", "16", "--spp", "1"]), 0);
    assert!(v_get(&lumis(&["diff", &a, &b, "--json"]), "mse") > 0.0);
    // --fov alone narrows the scene's camera.
    expect_code(
        &render(&scene, &b, &["--width", "16", "--spp", "1", "--fov", "20"]),
        0,
    );
    // Negative coordinates are values, not flags.
    expect_code(
        &render(
            &scene,
            &b,
            &[
                "--width",
                "8",
                "--spp",
                "1",
                "--look-from",
                "-1,-0.5,3",
                "--look-at",
                "0,0,-1",
            ],
        ),
        0,
    );
    // Usage errors.
    for bad in [
        vec!["--look-from", "0,0,3"],
        vec!["--look-at", "0,0,0"],
        vec!["--up", "0,0,1"],
        vec!["--look-from", "0,0,3", "--look-at", "0,0,3"],
        vec![
            "--look-from",
            "0,0,3",
            "--look-at",
            "0,0,0",
            "--up",
            "0,0,1",
        ],
        vec!["--look-from", "0,0", "--look-at", "0,0,0"],
        vec!["--look-from", "0,0,nan", "--look-at", "0,0,0"],
        vec!["--fov", "0"],
        vec!["--fov", "180"],
    ] {
        let mut args = vec!["--width", "8", "--spp", "1"];
        args.extend(bad.iter().copied());
        let o = render(&scene, &d.s("bad.png"), &args);
        expect_code(&o, 2);
    }
    // A camera name that does not exist is bad input, naming the file.
    let g = write_gltf_scene(&d);
    expect_code(
        &render(
            &g,
            &d.s("c.png"),
            &["--width", "8", "--spp", "1", "--camera", "cam"],
        ),
        0,
    );
    let o = render(
        &g,
        &d.s("c.png"),
        &["--width", "8", "--spp", "1", "--camera", "nope"],
    );
    expect_code(&o, 1);
    assert!(stderr(&o).contains("nope"), "{}", stderr(&o));
}

#[test]
fn manifest_defaults_apply_and_flags_win() {
    let d = TempDir::new("manifest");
    write_obj_scene(&d);
    fs::write(
        d.path("m.toml"),
        "[[include]]\nfile = \"scene.obj\"\n\n[render]\nwidth = 24\nheight = 12\nspp = 3\nmax_depth = 4\nintegrator = \"nee\"\n",
    )
    .unwrap();
    let m = d.s("m.toml");
    let stats = d.path("m.json");
    let st = stats.to_str().unwrap();
    expect_code(&render(&m, &d.s("m.png"), &["--stats-json", st]), 0);
    let v = read_json(&stats);
    assert_eq!(
        (
            &v["width"],
            &v["height"],
            &v["spp"],
            &v["max_depth"],
            &v["integrator"]
        ),
        (
            &Value::from(24),
            &Value::from(12),
            &Value::from(3),
            &Value::from(4),
            &Value::from("nee")
        )
    );
    // One dimension on the command line: the other keeps the manifest's aspect.
    let o = render(
        &m,
        &d.s("m.png"),
        &[
            "--width",
            "48",
            "--spp",
            "1",
            "--integrator",
            "bsdf",
            "--max-depth",
            "2",
            "--stats-json",
            st,
        ],
    );
    expect_code(&o, 0);
    let v = read_json(&stats);
    assert_eq!(
        (
            &v["width"],
            &v["height"],
            &v["spp"],
            &v["max_depth"],
            &v["integrator"]
        ),
        (
            &Value::from(48),
            &Value::from(24),
            &Value::from(1),
            &Value::from(2),
            &Value::from("bsdf")
        )
    );

    fs::write(
        d.path("bad.toml"),
        "[[include]]\nfile = \"scene.obj\"\n[render]\nintegrator = \"bdpt\"\n",
    )
    .unwrap();
    let o = render(&d.s("bad.toml"), &d.s("b.png"), &["--width", "8"]);
    expect_code(&o, 1);
    assert!(stderr(&o).contains("bad.toml"), "{}", stderr(&o));
    fs::write(
        d.path("missing.toml"),
        "[[include]]\nfile = \"nowhere.obj\"\n",
    )
    .unwrap();
    let o = lumis(&["info", &d.s("missing.toml")]);
    expect_code(&o, 1);
    assert!(stderr(&o).contains("nowhere.obj"), "{}", stderr(&o));
}

// ---------------------------------------------------------------- info

#[test]
fn info_text_and_json() {
    let d = TempDir::new("info");
    let scene = write_obj_scene(&d);
    let o = lumis(&["info", &scene]);
    expect_code(&o, 0);
    let t = stdout(&o);
    for word in [
        "triangles",
        "emitters",
        "bounds",
        "camera",
        "materials",
        "warnings",
    ] {
        assert!(t.contains(word), "info lacks {word}:\n{t}");
    }

    let o = lumis(&["info", &scene, "--json"]);
    expect_code(&o, 0);
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    for key in [
        "triangles",
        "emissive_triangles",
        "emissive_objects",
        "total_power",
        "bounds_min",
        "bounds_max",
        "camera",
        "warnings",
        "materials",
        "objects",
    ] {
        assert!(v.get(key).is_some(), "info --json lacks {key}: {v}");
    }
    assert_eq!(v["triangles"], 6);
    assert_eq!(v["emissive_triangles"], 2);
    assert_eq!(v["emissive_objects"], 1);
    // Φ = π · A · 2 · lum(Le) = π · 0.36 · 2 · 10.
    let phi = std::f64::consts::PI * 0.36 * 2.0 * 10.0;
    let p = v["total_power"].as_f64().unwrap();
    assert!(
        (p - phi).abs() < 1e-3 * phi,
        "total power {p}, expected {phi}"
    );
    assert_eq!(v["bounds_min"], serde_json::json!([-1.0, -1.0, -1.0]));
    assert_eq!(v["bounds_max"], serde_json::json!([1.0, 1.0, 1.0]));
    assert!(v["warnings"].is_array());
    assert!(v["materials"]["diffuse"].as_u64().unwrap() >= 2);

    let g = write_gltf_scene(&d);
    let o = lumis(&["info", &g, "--json"]);
    expect_code(&o, 0);
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["camera"]["aspect"], 2.0);
}

// ---------------------------------------------------------------- bad input

#[test]
fn missing_scene_file() {
    let d = TempDir::new("missing");
    let f = d.s("nope.gltf");
    for o in [
        lumis(&["render", &f, "-o", &d.s("x.png")]),
        lumis(&["info", &f]),
    ] {
        expect_code(&o, 1);
        assert!(stderr(&o).contains("nope.gltf"), "{}", stderr(&o));
    }
    assert!(!d.path("x.png").exists());
}

#[test]
fn unreadable_scene_file() {
    use std::os::unix::fs::PermissionsExt;
    let d = TempDir::new("unreadable");
    let scene = write_obj_scene(&d);
    fs::set_permissions(&scene, fs::Permissions::from_mode(0o000)).unwrap();
    if fs::read(&scene).is_ok() {
        eprintln!(
            "note: running as root, chmod 000 does not stop reads: skipping unreadable-file case"
        );
        return;
    }
    let o = lumis(&["info", &scene]);
    expect_code(&o, 1);
    assert!(stderr(&o).contains("scene.obj"), "{}", stderr(&o));
}

#[test]
fn not_a_scene_and_malformed_files() {
    let d = TempDir::new("malformed");
    // A PNG renamed .gltf / .glb / .obj.
    let scene = write_obj_scene(&d);
    let png = d.s("real.png");
    expect_code(&render(&scene, &png, &["--width", "8", "--spp", "1"]), 0);
    let png_bytes = fs::read(&png).unwrap();
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("png.gltf", png_bytes.clone()),
        ("png.glb", png_bytes.clone()),
        (
            "bad.gltf",
            br#"{"asset": {"version": "2.0"}, "nodes": [ {"mesh": 0 "#.to_vec(),
        ),
        ("empty.gltf", Vec::new()),
        (
            "dangling.gltf",
            br#"{"asset":{"version":"2.0"},"scenes":[{"nodes":[0]}],"nodes":[{"mesh":3}]}"#
                .to_vec(),
        ),
        ("bad.toml", b"this is = = not toml [".to_vec()),
        ("empty.obj", Vec::new()),
    ];
    for (name, bytes) in cases {
        fs::write(d.path(name), bytes).unwrap();
        let o = lumis(&["info", &d.s(name)]);
        expect_code(&o, 1);
        assert!(stderr(&o).contains(name), "{name}: {}", stderr(&o));
        let o = render(&d.s(name), &d.s("out.png"), &["--width", "8", "--spp", "1"]);
        expect_code(&o, 1);
    }
    // Binary garbage named .obj must not panic either (exit 0 with nothing
    // to render is impossible: no triangles is an error).
    fs::write(d.path("garbage.obj"), png_bytes).unwrap();
    let o = lumis(&["info", &d.s("garbage.obj")]);
    assert_ne!(o.status.code(), Some(0));
    expect_code(&o, o.status.code().unwrap());
    assert!(!d.path("out.png").exists());
}

#[test]
fn wrong_extensions_are_usage_errors() {
    let d = TempDir::new("ext");
    let scene = write_obj_scene(&d);
    // Output format follows the extension: .jpg is not supported.
    for out in ["x.jpg", "x", "x.exr.tmp"] {
        let o = render(&scene, &d.s(out), &["--width", "8", "--spp", "1"]);
        expect_code(&o, 2);
    }
    // A file that is not a .gltf/.glb/.obj/.toml scene is bad input (exit 1, issue 14).
    fs::write(d.path("scene.fbx"), b"x").unwrap();
    fs::write(d.path("notes.txt"), b"x").unwrap();
    expect_code(
        &lumis(&["render", &d.s("scene.fbx"), "-o", &d.s("x.png")]),
        1,
    );
    expect_code(
        &lumis(&["render", &d.s("notes.txt"), "-o", &d.s("x.png")]),
        1,
    );
    expect_code(&lumis(&["info", &d.s("scene.fbx")]), 1);
    assert_eq!(fs::read_dir(&d.0).unwrap().count(), 4);
}

#[test]
fn conflicting_budgets_are_usage_errors() {
    let d = TempDir::new("conflict");
    let scene = write_obj_scene(&d);
    for pair in [
        ["--spp", "4", "--time", "1"],
        ["--spp", "4", "--ray-budget", "10"],
        ["--time", "1", "--ray-budget", "10"],
    ] {
        let o = render(&scene, &d.s("x.png"), &pair);
        expect_code(&o, 2);
        assert!(stderr(&o).contains("cannot be used with"), "{}", stderr(&o));
    }
}

#[test]
fn bad_numbers_are_usage_errors() {
    let d = TempDir::new("numbers");
    let scene = write_obj_scene(&d);
    for bad in [
        ["--width", "0"],
        ["--width", "10000000"],
        ["--height", "0"],
        ["--width", "-5"],
        ["--width", "abc"],
        ["--spp", "0"],
        ["--time", "0"],
        ["--time", "-1"],
        ["--time", "nan"],
        ["--ray-budget", "0"],
        ["--ray-budget", "inf"],
        ["--max-depth", "0"],
        ["--rr-depth", "0"],
        ["--rr-depth", "-1"],
        ["--rr-threshold", "0"],
        ["--rr-threshold", "1.5"],
        ["--rr-threshold", "nan"],
        ["--threads", "0"],
        ["--seed", "-1"],
        ["--exposure", "nan"],
    ] {
        let o = render(&scene, &d.s("x.png"), &bad);
        expect_code(&o, 2);
    }
    // Each side in range but too many pixels in all.
    let o = render(
        &scene,
        &d.s("x.png"),
        &["--width", "65536", "--height", "65536", "--spp", "1"],
    );
    expect_code(&o, 2);
    assert!(stderr(&o).contains("too large"), "{}", stderr(&o));
    assert!(!d.path("x.png").exists());
}

#[test]
fn unwritable_output_is_reported_before_rendering() {
    let d = TempDir::new("unwritable");
    let scene = write_obj_scene(&d);
    let o = render(&scene, &d.s("no/such/dir/x.png"), &TINY);
    expect_code(&o, 1);
    assert!(stderr(&o).contains("does not exist"), "{}", stderr(&o));
    let o = render(
        &scene,
        &d.s("x.png"),
        &["--spp", "1", "--stats-json", &d.s("nodir/s.json")],
    );
    expect_code(&o, 1);
}

#[test]
fn diff_errors() {
    let d = TempDir::new("diff-errors");
    let scene = write_obj_scene(&d);
    let a = d.s("a.exr");
    let b = d.s("b.exr");
    expect_code(&render(&scene, &a, &["--width", "16", "--spp", "1"]), 0);
    expect_code(&render(&scene, &b, &["--width", "8", "--spp", "1"]), 0);
    // Size mismatch.
    let o = lumis(&["diff", &a, &b]);
    expect_code(&o, 1);
    assert!(
        stderr(&o).contains("16x16") && stderr(&o).contains("8x8"),
        "{}",
        stderr(&o)
    );
    // Missing file.
    let o = lumis(&["diff", &a, &d.s("missing.exr")]);
    expect_code(&o, 1);
    assert!(stderr(&o).contains("missing.exr"));
    // Not an EXR.
    fs::write(d.path("fake.exr"), b"not an exr at all").unwrap();
    let o = lumis(&["diff", &d.s("fake.exr"), &a]);
    expect_code(&o, 1);
    assert!(stderr(&o).contains("fake.exr"));
    // Wrong arity.
    expect_code(&lumis(&["diff", &a]), 2);
}

// ---------------------------------------------------------------- Ctrl-C

/// Reads the child's stderr until the CLI's "first pass done" line (its
/// ready signal when stderr is not a terminal); returns the child and what
/// it printed so far. The rest of stderr stays readable from the child.
fn wait_for_first_pass(child: std::process::Child) -> (std::process::Child, String) {
    wait_for_stderr(child, "first pass done")
}

/// Reads the child's stderr until `needle` appears (see [`wait_for_first_pass`]).
fn wait_for_stderr(mut child: std::process::Child, needle: &str) -> (std::process::Child, String) {
    use std::io::Read;
    let mut err = child.stderr.take().expect("stderr piped");
    let mut seen = Vec::new();
    let mut byte = [0u8; 1];
    while !String::from_utf8_lossy(&seen).contains(needle) {
        match err.read(&mut byte) {
            Ok(1) => seen.push(byte[0]),
            _ => panic!(
                "render ended before its first pass: {}",
                String::from_utf8_lossy(&seen)
            ),
        }
    }
    child.stderr = Some(err);
    (child, String::from_utf8_lossy(&seen).into_owned())
}

#[test]
fn sigint_mid_render_writes_the_completed_passes() {
    let d = TempDir::new("sigint");
    let scene = write_obj_scene(&d);
    let out = d.path("int.exr");
    let stats = d.path("int.json");
    let child = Command::new(BIN)
        .args([
            "render",
            &scene,
            "-o",
            out.to_str().unwrap(),
            "--width",
            "64",
            "--spp",
            "100000000",
            "--stats-json",
            stats.to_str().unwrap(),
        ])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Ready signal: the CLI says when the first pass is done (no sleep).
    let child = wait_for_first_pass(child);
    let status = Command::new("kill")
        .args(["-INT", &child.0.id().to_string()])
        .status()
        .expect("cannot run kill");
    assert!(status.success());
    let o = child.0.wait_with_output().unwrap();
    expect_code(&o, 130);
    let err = format!("{}{}", child.1, stderr(&o));
    assert!(err.contains("interrupted"), "{err}");
    let img = lumis_cli::read_exr(&out).expect("the interrupted render left no valid image");
    assert_eq!((img.width, img.height), (64, 64));
    assert!(img.pixels.iter().all(|p| p.is_finite()));
    let v = read_json(&stats);
    assert_eq!(v["interrupted"], true);
    let spp = v["spp"].as_u64().unwrap();
    assert!(spp >= 1);
    // Whole passes only: exactly spp camera rays per pixel, and the image is
    // the uninterrupted render of spp passes, bit for bit.
    assert_eq!(v["rays_camera"].as_u64().unwrap(), 64 * 64 * spp);
    let whole = d.path("whole.exr");
    let spp = spp.to_string();
    let o = lumis(&[
        "render",
        &scene,
        "-o",
        whole.to_str().unwrap(),
        "--width",
        "64",
        "--spp",
        &spp,
        "--quiet",
    ]);
    expect_code(&o, 0);
    let whole = lumis_cli::read_exr(&whole).unwrap();
    assert!(
        img.pixels == whole.pixels,
        "the interrupted render is not the {spp}-pass render"
    );
}

#[test]
fn second_sigint_aborts_at_once() {
    let d = TempDir::new("sigint2");
    let scene = write_obj_scene(&d);
    let out = d.path("abort.exr");
    let child = Command::new(BIN)
        .args([
            "render",
            &scene,
            "-o",
            out.to_str().unwrap(),
            "--width",
            "256",
            "--spp",
            "100000000",
        ])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let (child, _) = wait_for_first_pass(child);
    let pid = child.id().to_string();
    let interrupt = || {
        assert!(
            Command::new("kill")
                .args(["-INT", &pid])
                .status()
                .unwrap()
                .success()
        );
    };
    interrupt();
    // Ready signal for the second: the handler has seen the first (two
    // signals sent back to back could merge into one pending signal).
    let (mut child, _) = wait_for_stderr(child, "Ctrl-C again to abort");
    interrupt();
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130));
    // Whatever the race between the two signals and the end of the pass, an
    // image that exists is a whole one, and no temporary file is left unless
    // the abort hit the write itself.
    if out.exists() {
        lumis_cli::read_exr(&out).expect("a partial image was left");
    }
    let hidden: Vec<_> = fs::read_dir(&d.0)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
        .map(|e| e.file_name())
        .collect();
    assert!(hidden.is_empty(), "temporary files left: {hidden:?}");
}

/// A scene outside the range lumis renders reliably (here the OBJ scaled
/// by 1e14) is rendered with a warning on stderr, not silently black.
#[test]
fn out_of_range_scale_is_warned_about() {
    let d = TempDir::new("scale");
    let obj: String = OBJ
        .lines()
        .map(|l| match l.strip_prefix("v ") {
            Some(v) => {
                let c: Vec<String> = v
                    .split(' ')
                    .map(|x| format!("{:e}", x.parse::<f64>().unwrap() * 1e14))
                    .collect();
                format!("v {}\n", c.join(" "))
            }
            None => format!("{l}\n"),
        })
        .collect();
    fs::write(d.path("scene.obj"), obj).unwrap();
    fs::write(d.path("scene.mtl"), MTL).unwrap();
    let out = d.s("far.exr");
    let o = lumis(&[
        "render",
        &d.s("scene.obj"),
        "-o",
        &out,
        "--width",
        "8",
        "--spp",
        "1",
    ]);
    expect_code(&o, 0);
    let err = stderr(&o);
    assert!(
        err.contains("warning:") && err.contains("f32 ray intersection overflows"),
        "{err}"
    );
    // The unscaled scene has no such warning.
    let o = lumis(&[
        "render",
        &write_obj_scene(&d),
        "-o",
        &out,
        "--width",
        "8",
        "--spp",
        "1",
    ]);
    expect_code(&o, 0);
    assert!(
        !stderr(&o).contains("f32 ray intersection"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn internal_errors_are_reported_not_panicked() {
    let d = TempDir::new("panic");
    let scene = write_obj_scene(&d);
    let o = Command::new(BIN)
        .args(["info", &scene])
        .env("LUMIS_TEST_INTERNAL_PANIC", "1")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(err.starts_with("internal error: deliberate panic"), "{err}");
    assert!(!err.contains("panicked at"), "{err}");
}

// ---------------------------------------------------------------- real scenes

fn repo_path(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

#[test]
fn shared_cornell_sphere_obj() {
    let p = repo_path("../../../shared/scenes/CornellBox-Sphere/CornellBox-Sphere.obj");
    if !p.exists() {
        eprintln!("note: {} absent, skipping", p.display());
        return;
    }
    let scene = p.to_str().unwrap();
    let o = lumis(&["info", scene, "--json"]);
    expect_code(&o, 0);
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert!(v["triangles"].as_u64().unwrap() > 0);
    assert!(v["emissive_triangles"].as_u64().unwrap() > 0);
    let d = TempDir::new("cornell");
    let o = render(scene, &d.s("c.png"), &["--width", "32", "--spp", "1"]);
    expect_code(&o, 0);
    assert_eq!(
        image::open(d.path("c.png")).unwrap().to_rgb8().dimensions(),
        (32, 32)
    );
}

#[test]
fn project_scenes_render() {
    let dir = repo_path("../../scenes");
    let mut scenes: Vec<PathBuf> = fs::read_dir(&dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| {
                    matches!(
                        p.extension().and_then(|e| e.to_str()),
                        Some("gltf" | "glb" | "toml")
                    )
                })
                .collect()
        })
        .unwrap_or_default();
    scenes.sort();
    if scenes.is_empty() {
        eprintln!("note: no scenes in {} yet, skipping", dir.display());
        return;
    }
    let d = TempDir::new("project");
    for s in &scenes {
        let scene = s.to_str().unwrap();
        let o = lumis(&["info", scene, "--json"]);
        expect_code(&o, 0);
        let o = render(scene, &d.s("p.png"), &["--width", "16", "--spp", "1"]);
        expect_code(&o, 0);
    }
}
