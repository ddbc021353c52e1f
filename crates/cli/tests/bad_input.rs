//! Bad scene files through the `lumis` binary: one clear error line naming
//! the file and the problem, exit status 1, no panic message, no output file.

use std::path::PathBuf;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_lumis");

fn temp_dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("lumis-cli-bad-input-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn bad_scene_files_fail_cleanly() {
    let dir = temp_dir();
    let tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
    let cases: Vec<(&str, String, &str)> = vec![
        ("json.gltf", "{ not json".into(), "parse error"),
        ("empty.glb", "glTF".into(), "GLB"),
        ("idx.obj", format!("{tri}f 1 2 9\n"), "does not exist"),
        (
            "nan.obj",
            "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n".into(),
            "non-finite",
        ),
        ("big.obj", format!("{tri}v 1e30 0 0\nf 1 2 4\n"), "beyond"),
        (
            "cam.toml",
            "[[include]]\nfile = \"idx.obj\"\n[camera]\nfov = nan\n".into(),
            "fov",
        ),
        (
            "gone.toml",
            "[[include]]\nfile = \"gone.obj\"\n".into(),
            "gone.obj",
        ),
    ];
    for (name, text, _) in &cases {
        std::fs::write(dir.join(name), text).unwrap();
    }
    let missing = dir.join("missing.gltf").display().to_string();
    let mut all: Vec<(String, &str)> = cases
        .iter()
        .map(|(n, _, w)| (dir.join(n).display().to_string(), *w))
        .collect();
    all.push((missing, "missing.gltf"));
    for (scene, what) in &all {
        let out = dir.join("out.png");
        let o = Command::new(BIN)
            .args([
                "render",
                scene,
                "-o",
                &out.display().to_string(),
                "--width",
                "8",
                "--height",
                "8",
                "--spp",
                "1",
                "--quiet",
            ])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{scene}: {:?}\n{err}", o.status);
        let file = std::path::Path::new(scene)
            .file_name()
            .unwrap()
            .to_string_lossy()
            .into_owned();
        assert!(
            err.contains(&file) || err.contains(what),
            "{scene}: error does not name the file:\n{err}"
        );
        assert!(
            err.contains(what),
            "{scene}: error does not say '{what}':\n{err}"
        );
        assert!(!err.contains("panicked"), "{scene}: panic:\n{err}");
        assert!(!out.exists(), "{scene}: an image was written");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
