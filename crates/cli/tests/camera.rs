//! Image orientation, field of view and aspect ratio, end to end: a glTF
//! file (written here) whose camera node is rotated and translated, with two
//! small emissive squares placed at known film coordinates — red towards the
//! top left, green towards the bottom right — rendered by the `lumis` binary
//! to EXR. SCENES.md: the camera looks down its node's local −Z with +Y up,
//! `yfov` in radians, height = width / `aspectRatio`. Each square must land
//! where the pinhole projection puts it (to a fraction of a pixel), so a
//! flipped axis, a transposed film, the fov taken as degrees or as the
//! horizontal one, or the aspect ratio ignored all fail.

use std::fs;
use std::path::PathBuf;
use std::process::{Command, Stdio};

use glam::DVec3;

const BIN: &str = env!("CARGO_BIN_EXE_lumis");

/// Film coordinates in [−1, 1]² (x right, y up) of the two squares' centres.
const RED: (f64, f64) = (-0.72, 0.55);
const GREEN: (f64, f64) = (0.5, -0.45);
const YFOV: f64 = 0.6;
const ASPECT: f64 = 1.5;
const WIDTH: u32 = 48;
/// Distance of the squares' plane from the camera, and their side.
const DEPTH: f64 = 5.0;
const SIDE: f64 = 0.3;

/// Standard base64 with padding (RFC 4648), as glTF data URIs carry it.
fn base64(data: &[u8]) -> String {
    use base64::Engine as _;
    base64::engine::general_purpose::STANDARD.encode(data)
}

/// The camera: at (1, 2, 3), rotated +90° about +Y, so it looks down −X
/// (local −Z), its right is −Z (local +X) and its up +Y.
const CAM_POS: DVec3 = DVec3::new(1.0, 2.0, 3.0);
const FORWARD: DVec3 = DVec3::new(-1.0, 0.0, 0.0);
const RIGHT: DVec3 = DVec3::new(0.0, 0.0, -1.0);
const UP: DVec3 = DVec3::new(0.0, 1.0, 0.0);

fn gltf() -> String {
    // A unit square in the local xy plane (normal +z), two triangles.
    let mut buf = Vec::new();
    for p in [
        [0f32, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    ] {
        for c in p {
            buf.extend_from_slice(&c.to_le_bytes());
        }
    }
    for i in [0u16, 1, 2, 0, 2, 3] {
        buf.extend_from_slice(&i.to_le_bytes());
    }
    let tan_half = (0.5 * YFOV).tan();
    // The square's node: the camera's rotation (local x → right, y → up,
    // +z towards the camera), scaled to SIDE, centred on the film point.
    let node = |(fx, fy): (f64, f64), mesh: u32| {
        let c = CAM_POS + DEPTH * (FORWARD + fx * tan_half * ASPECT * RIGHT + fy * tan_half * UP);
        let t = c - 0.5 * SIDE * (RIGHT + UP);
        format!(
            r#"{{"mesh": {mesh}, "translation": [{}, {}, {}], "rotation": [0, 0.70710678118654752, 0, 0.70710678118654752], "scale": [{SIDE}, {SIDE}, {SIDE}]}}"#,
            t.x, t.y, t.z
        )
    };
    format!(
        r#"{{
  "asset": {{"version": "2.0"}},
  "buffers": [{{"byteLength": {len}, "uri": "data:application/octet-stream;base64,{b64}"}}],
  "bufferViews": [
    {{"buffer": 0, "byteOffset": 0, "byteLength": 48}},
    {{"buffer": 0, "byteOffset": 48, "byteLength": 12}}
  ],
  "accessors": [
    {{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0,0,0], "max": [1,1,0]}},
    {{"bufferView": 1, "componentType": 5123, "count": 6, "type": "SCALAR"}}
  ],
  "materials": [
    {{"name": "red", "emissiveFactor": [1, 0, 0], "pbrMetallicRoughness": {{"baseColorFactor": [0, 0, 0, 1]}}}},
    {{"name": "green", "emissiveFactor": [0, 1, 0], "pbrMetallicRoughness": {{"baseColorFactor": [0, 0, 0, 1]}}}}
  ],
  "meshes": [
    {{"name": "red", "primitives": [{{"attributes": {{"POSITION": 0}}, "indices": 1, "material": 0}}]}},
    {{"name": "green", "primitives": [{{"attributes": {{"POSITION": 0}}, "indices": 1, "material": 1}}]}}
  ],
  "cameras": [{{"type": "perspective", "perspective": {{"yfov": {YFOV}, "aspectRatio": {ASPECT}, "znear": 0.01}}}}],
  "nodes": [
    {{"camera": 0, "translation": [{cx}, {cy}, {cz}], "rotation": [0, 0.70710678118654752, 0, 0.70710678118654752]}},
    {red},
    {green}
  ],
  "scenes": [{{"nodes": [0, 1, 2]}}],
  "scene": 0
}}"#,
        len = buf.len(),
        b64 = base64(&buf),
        cx = CAM_POS.x,
        cy = CAM_POS.y,
        cz = CAM_POS.z,
        red = node(RED, 0),
        green = node(GREEN, 1),
    )
}

/// Raster position (x right, y down, pixel units) of film point (fx, fy).
fn raster((fx, fy): (f64, f64), w: f64, h: f64) -> (f64, f64) {
    ((fx + 1.0) * 0.5 * w, (1.0 - fy) * 0.5 * h)
}

#[test]
fn emitters_land_where_the_camera_convention_puts_them() {
    let dir: PathBuf =
        std::env::temp_dir().join(format!("lumis-camera-test-{}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("camera.gltf");
    fs::write(&scene, gltf()).unwrap();
    let out = dir.join("camera.exr");
    let o = Command::new(BIN)
        .args([
            "render",
            scene.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--width",
            &WIDTH.to_string(),
            "--spp",
            "16",
            "--max-depth",
            "1",
            "--integrator",
            "bsdf",
            "--quiet",
        ])
        .stdin(Stdio::null())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let img = lumis_cli::read_exr(&out).unwrap();
    let _ = fs::remove_dir_all(&dir);
    // Height from the camera's aspect ratio.
    assert_eq!((img.width, img.height), (WIDTH, 32));
    let (w, h) = (img.width as f64, img.height as f64);
    for (name, film, channel) in [("red", RED, 0usize), ("green", GREEN, 1)] {
        // Centroid of the channel's radiance (a square parallel to the film
        // projects to a square: its centroid is the centre's projection).
        let (mut sx, mut sy, mut s) = (0.0, 0.0, 0.0);
        for y in 0..img.height {
            for x in 0..img.width {
                let p = img.get(x, y);
                let v = p[channel] as f64;
                assert!(p[2] == 0.0 && p.is_finite(), "({x}, {y}): {p:?}");
                sx += v * (x as f64 + 0.5);
                sy += v * (y as f64 + 0.5);
                s += v;
            }
        }
        // The square covers SIDE/DEPTH of the film's height 2·tan(yfov/2).
        let px_side = SIDE / DEPTH / (2.0 * (0.5 * YFOV).tan()) * h;
        assert!(
            (s - px_side * px_side).abs() < 0.05 * px_side * px_side,
            "{name}: {s} pixels of radiance, expected {:.3}",
            px_side * px_side
        );
        let (ex, ey) = raster(film, w, h);
        let (cx, cy) = (sx / s, sy / s);
        println!("{name}: centroid ({cx:.3}, {cy:.3}), predicted ({ex:.3}, {ey:.3})");
        assert!(
            (cx - ex).abs() < 0.1 && (cy - ey).abs() < 0.1,
            "{name} square at ({cx:.2}, {cy:.2}), predicted ({ex:.2}, {ey:.2})"
        );
    }
}
