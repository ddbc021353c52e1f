//! OBJ/MTL loading through `tobj`, with the material mapping of SCENES.md.
//!
//! * Groups and objects (`g`, `o`) become mesh objects (the unit of light
//!   selection); a group whose faces use several materials stays one object.
//! * Polygons are triangulated (fan) by `tobj`; positions, normals and texture
//!   coordinates are re-indexed to one index per vertex.
//! * Texture coordinates are flipped (v → 1 − v) to the glTF convention of
//!   [`crate::texture`].
//! * MTL → material model, in this order:
//!   1. `illum` 4, 6 or 7, or `d` < 1, or `Tr` > 0: dielectric, IOR `Ni` (1.5 when absent);
//!   2. `illum` 3 or 5: perfect mirror with reflectance `Ks` (conductor, F0 = `Ks`, α = 0);
//!      `Pm` ≥ 0.5: conductor with F0 = `Kd`, α = `Pr`²;
//!   3. `illum` 2 with `Ks` > 0: plastic, base `Kd`, α = sqrt(2 / (`Ns` + 2)),
//!      IOR `Ni` (1.5 when absent or 1);
//!   4. otherwise Lambertian with albedo `Kd` (0.8 grey when absent), times `map_Kd`.
//!
//!   `Ke` is the emitted radiance of any of them.
//! * Warnings (never errors): a missing or unreadable `.mtl` (default grey
//!   material), an unknown `usemtl` name, unknown OBJ or MTL statements (once
//!   per file, naming the statement), a texture that cannot be decoded.
//! * Errors: unreadable file, syntax errors, faces referring to vertices that
//!   do not exist, non-finite coordinates.

use std::cell::RefCell;
use std::collections::{BTreeSet, HashMap};
use std::path::{Path, PathBuf};

use glam::{Vec2, Vec3};
use lumis_materials::{Bsdf, Material};

use crate::gltf_loader::MAX_IOR;
use crate::parts::{ColourKind, MAX_TRIANGLES, MAX_VERTICES, Parts, sanitize_colour};
use crate::{LoadOptions, SceneError, Texture};

/// OBJ statements `tobj` understands (or that we deliberately ignore silently).
const KNOWN_OBJ: &[&str] = &["v", "vt", "vn", "f", "l", "o", "g", "s", "mtllib", "usemtl"];
/// MTL statements that `tobj` keeps as unknown parameters but that we read.
const READ_UNKNOWN_MTL: &[&str] = &["Tr", "Pm", "Pr"];

fn parse_f32(s: Option<&String>) -> Option<f32> {
    s.and_then(|s| s.split_whitespace().next()?.parse::<f32>().ok())
        .filter(|v| v.is_finite())
}

/// The MTL → material model mapping of SCENES.md (see the module docs).
///
/// Colours follow the policy of [`sanitize_colour`]: `Kd`, `Ks` are
/// reflectances clamped to [0, 1], `Ke` a radiance clamped to
/// [0, `MAX_RADIANCE`], non-finite channels become 0 — each with a warning.
pub(crate) fn map_material(
    m: &tobj::Material,
    warnings: &mut Vec<String>,
    file: &Path,
) -> Material {
    let illum = m.illumination_model;
    let mut colour = |c: Option<[f32; 3]>, kind, field| {
        c.map(|c| sanitize_colour(c, kind, file, &m.name, field, warnings))
    };
    let kd = colour(m.diffuse, ColourKind::Reflectance, "Kd").unwrap_or(Vec3::splat(0.8));
    let ks = colour(m.specular, ColourKind::Reflectance, "Ks").unwrap_or(Vec3::ZERO);
    let ke = colour(m.emissive, ColourKind::Radiance, "Ke").unwrap_or(Vec3::ZERO);
    let d = m.dissolve.filter(|v| v.is_finite());
    let tr = parse_f32(m.unknown_param.get("Tr"));
    let pm = parse_f32(m.unknown_param.get("Pm"));
    let pr = parse_f32(m.unknown_param.get("Pr"))
        .unwrap_or(0.0)
        .clamp(0.0, 1.0);
    let ni = m
        .optical_density
        .filter(|v| v.is_finite() && *v > 0.0 && *v <= MAX_IOR);
    if m.optical_density.is_some() && ni.is_none() {
        warnings.push(format!(
            "{}: material '{}': invalid Ni {:?}, using 1.5",
            file.display(),
            m.name,
            m.optical_density
        ));
    }
    let bsdf = if matches!(illum, Some(4 | 6 | 7))
        || d.is_some_and(|d| d < 1.0)
        || tr.is_some_and(|t| t > 0.0)
    {
        Bsdf::Dielectric {
            eta: ni.unwrap_or(1.5),
        }
    } else if matches!(illum, Some(3 | 5)) {
        Bsdf::Conductor { f0: ks, alpha: 0.0 }
    } else if pm.is_some_and(|pm| pm >= 0.5) {
        Bsdf::Conductor {
            f0: kd,
            alpha: pr * pr,
        }
    } else if illum == Some(2) && ks.max_element() > 0.0 {
        let ns = m
            .shininess
            .filter(|v| v.is_finite())
            .unwrap_or(0.0)
            .max(0.0);
        // α = sqrt(2 / (Ns + 2)) ∈ (0, 1] for Ns ≥ 0.
        let eta = match ni {
            Some(n) if n != 1.0 => n,
            _ => 1.5,
        };
        Bsdf::Plastic {
            albedo: kd,
            eta,
            alpha: (2.0 / (ns + 2.0)).sqrt(),
        }
    } else {
        Bsdf::Diffuse { albedo: kd }
    };
    Material {
        name: m.name.clone(),
        bsdf,
        emission: ke,
        base_color_texture: None,
    }
}

fn default_material() -> Material {
    Material::new(
        "default",
        Bsdf::Diffuse {
            albedo: Vec3::splat(0.8),
        },
    )
}

/// The file name of a `map_Kd` statement: options (`-s 1 1 1`, `-bm 0.5`, …)
/// precede it, so take the last whitespace-separated token.
fn texture_file(spec: &str) -> &str {
    spec.split_whitespace().last().unwrap_or(spec)
}

/// Read and parse an MTL library. Only a regular file is read (an `mtllib`
/// naming `/dev/zero` must not fill memory), and colour statements are
/// normalised first: MTL allows `Kd r` for `Kd r r r`, which `tobj` 4.0 does
/// not parse (it panics on fewer than three numbers); a statement with two
/// numbers is malformed and dropped here, so the library gets the default
/// colour for it rather than taking the whole file down.
fn load_mtl(file: &Path) -> tobj::MTLLoadResult {
    let bytes = crate::parts::read_file(file).map_err(|_| tobj::LoadError::OpenFileFailed)?;
    let text = String::from_utf8_lossy(&bytes);
    let mut fixed = String::with_capacity(text.len() + 16);
    for line in text.lines() {
        let mut words = line.split_whitespace();
        let key = words.next();
        if matches!(key, Some("Ka" | "Kd" | "Ks" | "Ke")) {
            let rest: Vec<&str> = words.collect();
            match rest.len() {
                0 | 2 => continue,
                1 => {
                    let v = rest[0];
                    fixed.push_str(&format!("{} {v} {v} {v}\n", key.unwrap_or_default()));
                    continue;
                }
                _ => {}
            }
        }
        fixed.push_str(line);
        fixed.push('\n');
    }
    // tobj's MTL parser has panicked on malformed input before: keep it contained.
    std::panic::catch_unwind(|| tobj::load_mtl_buf(&mut std::io::Cursor::new(fixed.as_bytes())))
        .unwrap_or(Err(tobj::LoadError::MaterialParseError))
}

pub(crate) fn load(path: &Path, opts: &LoadOptions) -> Result<Parts, SceneError> {
    // As for glTF: a panic inside the parser on a malformed file must surface
    // as an error naming the file, never abort the caller.
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| load_inner(path, opts))) {
        Ok(r) => r,
        Err(_) => Err(SceneError::parse(
            path,
            "malformed OBJ/MTL (parser panicked)",
        )),
    }
}

fn load_inner(path: &Path, opts: &LoadOptions) -> Result<Parts, SceneError> {
    let bytes = crate::parts::read_file(path).map_err(|e| SceneError::io(path, e))?;
    if let Some(name) = &opts.camera {
        // OBJ has no cameras.
        return Err(SceneError::CameraNotFound {
            path: path.to_path_buf(),
            name: name.clone(),
            available: Vec::new(),
        });
    }
    let text = String::from_utf8_lossy(&bytes);
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let mut warnings = Vec::new();

    // Unknown OBJ statements: one warning per statement name for this file.
    let mut unknown: BTreeSet<&str> = BTreeSet::new();
    for line in text.lines() {
        if let Some(word) = line.split_whitespace().next()
            && !word.starts_with('#')
            && !KNOWN_OBJ.contains(&word)
        {
            unknown.insert(word);
        }
    }
    for word in &unknown {
        warnings.push(format!(
            "{}: ignored unknown OBJ statement '{word}'",
            path.display()
        ));
    }

    // Material libraries, relative to the OBJ's folder; failures become warnings.
    let mtl_files: RefCell<Vec<(PathBuf, Result<(), String>)>> = RefCell::new(Vec::new());
    let loader = |p: &Path| {
        let full = dir.join(p);
        let r = load_mtl(&full);
        let status = match &r {
            Ok(_) => Ok(()),
            Err(tobj::LoadError::OpenFileFailed) => Err("cannot be opened".to_string()),
            Err(e) => Err(format!("cannot be parsed ({e:?})")),
        };
        mtl_files.borrow_mut().push((full, status));
        r
    };
    let opts = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ..Default::default()
    };
    let mut reader = std::io::Cursor::new(&bytes[..]);
    let (models, materials) =
        tobj::load_obj_buf(&mut reader, &opts, loader).map_err(|e| match e {
            tobj::LoadError::FaceVertexOutOfBounds
            | tobj::LoadError::FaceTexCoordOutOfBounds
            | tobj::LoadError::FaceNormalOutOfBounds => SceneError::invalid(
                path,
                format!("a face refers to a vertex that does not exist ({e:?})"),
            ),
            e => SceneError::parse(path, format!("{e:?}")),
        })?;

    let mut parts = Parts::default();
    let mut mtl_warned: BTreeSet<(PathBuf, String)> = BTreeSet::new();
    for (file, status) in mtl_files.into_inner() {
        if let Err(why) = status {
            warnings.push(format!(
                "{}: material library {} {why}; using a default grey material",
                path.display(),
                file.display()
            ));
        } else if let Ok(mats) = load_mtl(&file) {
            // Unknown MTL statements, once per file (read again cheaply: MTL files are small).
            for m in &mats.0 {
                for k in m.unknown_param.keys() {
                    if !READ_UNKNOWN_MTL.contains(&k.as_str()) {
                        mtl_warned.insert((file.clone(), k.clone()));
                    }
                }
            }
        }
    }
    for (file, k) in mtl_warned {
        warnings.push(format!("{}: ignored MTL statement '{k}'", file.display()));
    }

    let materials = materials.unwrap_or_default();
    // `usemtl` names that no library defines get the default material.
    let mut unknown_mtl: BTreeSet<&str> = BTreeSet::new();
    for line in text.lines() {
        if let Some(name) = line.trim_start().strip_prefix("usemtl ") {
            let name = name.trim();
            if !name.is_empty() && !materials.iter().any(|m| m.name == name) {
                unknown_mtl.insert(name);
            }
        }
    }
    for name in unknown_mtl {
        warnings.push(format!(
            "{}: usemtl '{name}' names no material; using a default grey material",
            path.display()
        ));
    }
    let mut texture_cache: HashMap<PathBuf, Option<u32>> = HashMap::new();
    for m in &materials {
        let mut mat = map_material(m, &mut warnings, path);
        if let Some(spec) = &m.diffuse_texture
            && matches!(mat.bsdf, Bsdf::Diffuse { .. })
        {
            let file = dir.join(texture_file(spec));
            let entry = texture_cache.entry(file.clone()).or_insert_with(|| {
                let decoded = crate::parts::read_file(&file)
                    .map_err(|e| e.to_string())
                    .and_then(|b| Texture::decode_srgb(file.display().to_string(), &b));
                match decoded {
                    Ok(t) => {
                        parts.textures.push(t);
                        Some((parts.textures.len() - 1) as u32)
                    }
                    Err(e) => {
                        warnings.push(format!(
                            "{}: material '{}': texture {} not used: {e}",
                            path.display(),
                            m.name,
                            file.display()
                        ));
                        None
                    }
                }
            });
            mat.base_color_texture = *entry;
        }
        // map_d: a cut-out where its value is below 0.5 (glTF MASK).
        if let Some(spec) = &m.dissolve_texture {
            let file = dir.join(texture_file(spec));
            match crate::parts::read_file(&file)
                .map_err(|e| e.to_string())
                .and_then(|b| Texture::decode_linear(file.display().to_string(), &b))
            {
                Ok(t) => {
                    parts.textures.push(t);
                    let texture = (parts.textures.len() - 1) as u32;
                    let mi = parts.materials.len();
                    parts.maps.resize(mi, Default::default());
                    parts.maps.push(crate::texture::MaterialMaps {
                        alpha_mode: crate::texture::AlphaMode::Mask(0.5),
                        opacity: Some(crate::texture::TexRef {
                            texture,
                            transform: crate::texture::UvTransform::IDENTITY,
                            set: 0,
                        }),
                        ..Default::default()
                    });
                }
                Err(e) => warnings.push(format!(
                    "{}: material '{}': map_d {} not used: {e}",
                    path.display(),
                    m.name,
                    file.display()
                )),
            }
        }
        for (map, statement) in [
            (&m.specular_texture, "map_Ks"),
            (&m.shininess_texture, "map_Ns"),
            (&m.normal_texture, "map_Bump/bump"),
        ] {
            if map.is_some() {
                warnings.push(format!(
                    "{}: material '{}': {statement} is not modelled and is ignored",
                    path.display(),
                    m.name
                ));
            }
        }
        parts.materials.push(mat);
    }
    let mut default_index: Option<u32> = None;

    let mut object_of_name: HashMap<String, u32> = HashMap::new();
    let mut total = 0usize;
    for model in &models {
        let mesh = &model.mesh;
        let nv = mesh.positions.len() / 3;
        total += mesh.indices.len() / 3;
        if total > MAX_TRIANGLES {
            return Err(SceneError::invalid(path, "more than 2^27 triangles"));
        }
        if parts.mesh.positions.len() + nv > MAX_VERTICES {
            return Err(SceneError::invalid(path, "more than 2^27 vertices"));
        }
        if mesh.positions.iter().any(|c| !c.is_finite()) {
            return Err(SceneError::invalid(
                path,
                format!(
                    "object '{}' has a vertex with non-finite coordinates",
                    model.name
                ),
            ));
        }
        if let Some(&i) = mesh.indices.iter().find(|&&i| i as usize >= nv) {
            return Err(SceneError::invalid(
                path,
                format!(
                    "object '{}': vertex index {i} out of range ({nv} vertices)",
                    model.name
                ),
            ));
        }
        let material = match mesh.material_id {
            Some(i) if i < parts.materials.len() => i as u32,
            _ => *default_index.get_or_insert_with(|| {
                parts.materials.push(default_material());
                (parts.materials.len() - 1) as u32
            }),
        };
        let object = *object_of_name
            .entry(model.name.clone())
            .or_insert_with(|| parts.mesh.add_object(model.name.clone()));
        let base = parts.mesh.positions.len() as u32;
        let has_n = mesh.normals.len() == mesh.positions.len();
        let has_uv = mesh.texcoords.len() / 2 == nv;
        for v in 0..nv {
            parts.mesh.positions.push(Vec3::new(
                mesh.positions[3 * v],
                mesh.positions[3 * v + 1],
                mesh.positions[3 * v + 2],
            ));
            let n = if has_n {
                Vec3::new(
                    mesh.normals[3 * v],
                    mesh.normals[3 * v + 1],
                    mesh.normals[3 * v + 2],
                )
                .try_normalize()
                .unwrap_or(Vec3::ZERO)
            } else {
                Vec3::ZERO
            };
            parts.mesh.normals.push(n);
            let uv = if has_uv {
                Vec2::new(mesh.texcoords[2 * v], 1.0 - mesh.texcoords[2 * v + 1])
            } else {
                Vec2::ZERO
            };
            parts.mesh.uvs.push(uv);
        }
        for t in mesh.indices.chunks_exact(3) {
            parts
                .mesh
                .triangles
                .push([base + t[0], base + t[1], base + t[2]]);
            parts.mesh.material.push(material);
            parts.mesh.object.push(object);
        }
    }
    if parts.materials.is_empty() {
        parts.materials.push(default_material());
    }
    parts.warnings = warnings;
    Ok(parts)
}
