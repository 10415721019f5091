//! Mutation fuzzing of the three loaders (glTF/GLB, OBJ, pattern JSON), without a nightly
//! toolchain: real files and small generated ones are mutated (bit flips, insertions,
//! deletions, truncations, splices, GLB chunk-length lies, glTF/pattern JSON fields set to
//! huge/negative/zero/wrong-typed values or removed, OBJ faces with bad indices) and every
//! input must give `Ok` with a valid result or an `Err` with a message, never a panic or a
//! hang. A panicking input is saved under `tests/fuzz_regressions/` (replayed by
//! `regressions_do_not_panic`). Iterations per loader: `TRYON_FUZZ_ITERS` (default 300), e.g.
//! `TRYON_FUZZ_ITERS=200000 cargo test --release --test fuzz_loaders -- --nocapture`.

use glam::Vec3;
use serde_json::Value;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use tryon::mesh::import::{load_mesh_bytes, Units};

/// Slowest an input may take before it counts as a hang.
const SLOW: Duration = Duration::from_secs(2);

fn iters() -> usize {
    std::env::var("TRYON_FUZZ_ITERS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(300)
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// xorshift64*: deterministic, seedable, no dependency.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
    fn chance(&mut self, one_in: usize) -> bool {
        self.below(one_in) == 0
    }
}

/// Values that break parsers and size computations.
const INTERESTING_U32: [u32; 8] = [
    0,
    1,
    3,
    0x7fff_ffff,
    0x8000_0000,
    0xffff_fff0,
    0xffff_ffff,
    12,
];
const INTERESTING_NUM: [f64; 10] = [
    0.0,
    -1.0,
    1e300,
    -1e300,
    4294967295.0,
    4294967296.0,
    9.007e15,
    1e-300,
    0.5,
    2147483648.0,
];

/// One random byte-level mutation of `b` (`other` is a second seed to splice from).
fn mutate_bytes(rng: &mut Rng, b: &mut Vec<u8>, other: &[u8]) {
    let n = b.len();
    match rng.below(8) {
        0 if n > 0 => {
            let i = rng.below(n);
            b[i] ^= 1 << rng.below(8);
        }
        1 => {
            let i = rng.below(n + 1);
            let k = 1 + rng.below(16);
            for _ in 0..k {
                b.insert(i.min(b.len()), rng.next() as u8);
            }
        }
        2 if n > 0 => {
            let i = rng.below(n);
            let k = (1 + rng.below(64)).min(n - i);
            b.drain(i..i + k);
        }
        3 => b.truncate(rng.below(n + 1)),
        4 if !other.is_empty() => {
            let i = rng.below(n + 1);
            let j = rng.below(other.len());
            let k = (1 + rng.below(256)).min(other.len() - j);
            b.splice(i..(i + k).min(n), other[j..j + k].iter().copied());
        }
        5 if n >= 4 => {
            let i = rng.below(n - 3);
            let v = INTERESTING_U32[rng.below(INTERESTING_U32.len())];
            b[i..i + 4].copy_from_slice(&v.to_le_bytes());
        }
        6 if n > 0 => {
            let i = rng.below(n);
            let k = (1 + rng.below(64)).min(n - i);
            let chunk: Vec<u8> = b[i..i + k].to_vec();
            b.splice(i..i, chunk);
        }
        _ if n > 0 => {
            let i = rng.below(n);
            b[i] = [0u8, 0xff, b'-', b'9', b'.', b'e', b'/', b'"'][rng.below(8)];
        }
        _ => b.push(rng.next() as u8),
    }
}

/// Every leaf path of a JSON value (object keys and array indices).
fn leaves(v: &Value, path: &mut Vec<Value>, out: &mut Vec<Vec<Value>>) {
    out.push(path.clone());
    match v {
        Value::Object(m) => {
            for (k, c) in m {
                path.push(Value::String(k.clone()));
                leaves(c, path, out);
                path.pop();
            }
        }
        Value::Array(a) => {
            for (i, c) in a.iter().enumerate() {
                path.push(Value::from(i));
                leaves(c, path, out);
                path.pop();
            }
        }
        _ => {}
    }
}

fn at_mut<'a>(v: &'a mut Value, path: &[Value]) -> Option<&'a mut Value> {
    let mut cur = v;
    for p in path {
        cur = match p {
            Value::String(k) => cur.get_mut(k.as_str())?,
            Value::Number(i) => cur.get_mut(i.as_u64()? as usize)?,
            _ => return None,
        };
    }
    Some(cur)
}

/// One structural JSON mutation: a node replaced by a huge/negative/zero number, a string, an
/// empty array/object or null; removed from its parent; or an array element duplicated.
fn mutate_json(rng: &mut Rng, v: &mut Value) {
    let mut all = Vec::new();
    leaves(v, &mut Vec::new(), &mut all);
    let path = all[rng.below(all.len())].clone();
    let op = rng.below(7);
    if op == 5 && !path.is_empty() {
        let (last, parent) = path.split_last().expect("non-empty");
        if let Some(p) = at_mut(v, parent) {
            match (p, last) {
                (Value::Object(m), Value::String(k)) => {
                    m.remove(k);
                }
                (Value::Array(a), Value::Number(i)) => {
                    let i = i.as_u64().unwrap_or(0) as usize;
                    if i < a.len() {
                        a.remove(i);
                    }
                }
                _ => {}
            }
        }
        return;
    }
    let Some(node) = at_mut(v, &path) else {
        return;
    };
    *node = match op {
        0 | 1 => {
            let x = INTERESTING_NUM[rng.below(INTERESTING_NUM.len())];
            match node.as_f64() {
                Some(old) if rng.chance(2) => serde_json::json!(old * x),
                _ => serde_json::json!(x),
            }
        }
        2 => Value::String("x".into()),
        3 => Value::Array(Vec::new()),
        4 => Value::Object(Default::default()),
        _ => match node.clone() {
            Value::Array(mut a) if !a.is_empty() => {
                let e = a[rng.below(a.len())].clone();
                a.push(e);
                Value::Array(a)
            }
            _ => Value::Null,
        },
    };
}

/// GLB container: (JSON, BIN) of a well-formed file.
fn glb_split(b: &[u8]) -> Option<(Value, Vec<u8>)> {
    let u = |o: usize| Some(u32::from_le_bytes(b.get(o..o + 4)?.try_into().ok()?) as usize);
    let jl = u(12)?;
    let json: Value = serde_json::from_slice(b.get(20..20 + jl)?).ok()?;
    let bo = 20 + jl;
    let bin = match u(bo) {
        Some(bl) => b.get(bo + 8..bo + 8 + bl)?.to_vec(),
        None => Vec::new(),
    };
    Some((json, bin))
}

/// Builds a GLB from JSON and BIN, optionally lying about one length field.
fn glb_join(json: &Value, bin: &[u8], rng: &mut Rng, lie: bool) -> Vec<u8> {
    let mut j = serde_json::to_vec(json).unwrap_or_default();
    while j.len() % 4 != 0 {
        j.push(b' ');
    }
    let mut out = Vec::new();
    let total = 12 + 8 + j.len() + if bin.is_empty() { 0 } else { 8 + bin.len() };
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(j.len() as u32).to_le_bytes());
    out.extend_from_slice(&0x4E4F_534Au32.to_le_bytes());
    out.extend_from_slice(&j);
    if !bin.is_empty() {
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(&0x004E_4942u32.to_le_bytes());
        out.extend_from_slice(bin);
    }
    if lie {
        let at = [8usize, 12, 20 + j.len()][rng.below(3)];
        if at + 4 <= out.len() {
            let v = INTERESTING_U32[rng.below(INTERESTING_U32.len())];
            out[at..at + 4].copy_from_slice(&v.to_le_bytes());
        }
    }
    out
}

/// A loader under test: Ok, or the error's message.
type Check = dyn Fn(&[u8]) -> Result<(), String>;

/// Outcome counters of one loader's run.
#[derive(Default, Debug)]
struct Tally {
    tried: usize,
    ok: usize,
    err: usize,
    panics: Vec<String>,
    slow: Vec<String>,
}

/// Saves a crashing input (small ones only) and returns where.
fn save_regression(name: &str, ext: &str, data: &[u8]) -> String {
    let dir = root().join("tests/fuzz_regressions");
    if data.len() > 64 * 1024 {
        return format!("(input of {} bytes not saved)", data.len());
    }
    let _ = std::fs::create_dir_all(&dir);
    let h = data.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x100_0000_01b3)
    });
    let p = dir.join(format!("{name}-{h:016x}.{ext}"));
    let _ = std::fs::write(&p, data);
    p.display().to_string()
}

/// Runs `f` on `data`, recording panics (saving the input), slow inputs and the outcome.
fn try_one(t: &mut Tally, name: &str, ext: &str, data: &[u8], f: &Check) {
    t.tried += 1;
    let t0 = Instant::now();
    match catch_unwind(AssertUnwindSafe(|| f(data))) {
        Ok(Ok(())) => t.ok += 1,
        Ok(Err(msg)) => {
            assert!(!msg.trim().is_empty(), "{name}: an error without a message");
            t.err += 1;
        }
        Err(p) => {
            let what = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            t.panics
                .push(format!("{what} -> {}", save_regression(name, ext, data)));
        }
    }
    let dt = t0.elapsed();
    if dt > SLOW {
        t.slow.push(format!(
            "{:.1} s -> {}",
            dt.as_secs_f64(),
            save_regression(&format!("{name}-slow"), ext, data)
        ));
    }
}

/// The mesh loader on `data` named `file.<ext>`: Ok must be a valid mesh.
fn mesh_check(ext: &str) -> impl Fn(&[u8]) -> Result<(), String> + '_ {
    move |data: &[u8]| {
        let path = std::env::temp_dir().join(format!("tryon-fuzz-none/input.{ext}"));
        match load_mesh_bytes(&path, data, Units::M) {
            Ok(l) => {
                let m = &l.mesh;
                assert!(!m.triangles.is_empty(), "Ok without triangles");
                assert!(
                    m.positions.iter().all(|p| p.is_finite()),
                    "non-finite position"
                );
                assert!(m.normals.iter().all(|n| n.is_finite()), "non-finite normal");
                assert_eq!(m.normals.len(), m.positions.len());
                let n = m.positions.len();
                assert!(
                    m.triangles.iter().flatten().all(|&i| (i as usize) < n),
                    "index out of range"
                );
                Ok(())
            }
            Err(e) => Err(e.to_string()),
        }
    }
}

/// Pattern text → pattern → garment mesh → cloth: Ok must be finite and in range.
fn pattern_check(data: &[u8]) -> Result<(), String> {
    let text = String::from_utf8_lossy(data);
    let pattern = tryon::garment::pattern::parse_pattern(&text, "fuzz.json", "fuzz")
        .map_err(|e| e.to_string())?;
    // a coarse mesh keeps big-but-valid mutants cheap; robustness does not depend on it
    let params = tryon::params::SimParams {
        particle_spacing_m: 0.04,
        ..Default::default()
    };
    let body = tryon::garment::reference_body_aabb();
    let (g, _) = tryon::garment::build_garment(&pattern, &body, params.particle_spacing_m as f64)
        .map_err(|e| e.to_string())?;
    assert!(
        g.positions.iter().all(|p| p.is_finite()),
        "non-finite garment vertex"
    );
    let n = g.positions.len();
    assert!(g.triangles.iter().flatten().all(|&i| (i as usize) < n));
    let cloth = tryon::garment::sew::garment_to_cloth(&g, &params);
    assert!(cloth.pos.iter().all(|p| p.is_finite()));
    assert!(
        cloth.mass.iter().all(|m| m.is_finite() && *m > 0.0),
        "bad mass"
    );
    let np = cloth.pos.len() as u32;
    assert!(cloth.stretch.iter().all(|s| s.i < np && s.j < np));
    Ok(())
}

/// A small closed mesh as OBJ text.
fn small_obj() -> Vec<u8> {
    let m = tryon::body::shapes::uv_sphere(Vec3::new(0.0, 1.0, 0.0), 0.3, 5, 8);
    let mut s = String::from("# sphere\no ball\n");
    for p in &m.positions {
        s += &format!("v {} {} {}\n", p.x, p.y, p.z);
    }
    for t in &m.triangles {
        s += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    s += "f 1 2 3 4\nf -1 -2 -3\n";
    s.into_bytes()
}

fn small_glb() -> Vec<u8> {
    let m = tryon::body::shapes::uv_sphere(Vec3::new(0.0, 1.0, 0.0), 0.3, 5, 8);
    tryon::mesh::gltf_write::glb_bytes(&m, None).expect("glb")
}

/// Seed files of one kind: generated ones, bundled ones and shared data (when present; large
/// ones only in long runs).
fn seeds(kind: &str, long: bool) -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    let mut files: Vec<PathBuf> = Vec::new();
    let data = root().join("../shared/data");
    match kind {
        "glb" => {
            out.push(small_glb());
            files.push(root().join("assets/mannequin.glb"));
            if long {
                for f in ["cesium-man.glb", "makehuman-female.glb"] {
                    files.push(data.join("avatars").join(f));
                }
            }
        }
        "obj" => {
            out.push(small_obj());
            if long {
                files.push(data.join("objects/spot.obj"));
            }
        }
        _ => {
            for d in [
                root().join("garments"),
                data.join("patterns/gpg"),
                data.join("patterns/garmentcode"),
            ] {
                if let Ok(rd) = std::fs::read_dir(&d) {
                    let mut v: Vec<PathBuf> = rd.flatten().map(|e| e.path()).collect();
                    v.sort();
                    files.extend(
                        v.into_iter()
                            .filter(|p| p.extension().is_some_and(|e| e == "json")),
                    );
                }
            }
        }
    }
    for f in files {
        match std::fs::read(&f) {
            Ok(b) => out.push(b),
            Err(_) => eprintln!("fuzz: seed {} not found, skipped", f.display()),
        }
    }
    out
}

/// Mutates a seed of `kind` into one input.
fn make_input(rng: &mut Rng, kind: &str, seeds: &[Vec<u8>]) -> Vec<u8> {
    // big seeds are mutated rarely (each load costs a lot more)
    let pick = if seeds.len() > 1 && rng.chance(4) {
        1 + rng.below(seeds.len() - 1)
    } else {
        0
    };
    let seed = &seeds[pick];
    let other = &seeds[rng.below(seeds.len())];
    let rounds = 1 + rng.below(3);
    match (kind, rng.below(3)) {
        ("glb", 0) | ("glb", 1) => {
            if let Some((mut json, bin)) = glb_split(seed) {
                for _ in 0..rounds {
                    mutate_json(rng, &mut json);
                }
                let lie = rng.chance(3);
                return glb_join(&json, &bin, rng, lie);
            }
            seed.clone()
        }
        ("pattern", 0) | ("pattern", 1) => {
            let text = tryon::garment::pattern::strip_json_comments(&String::from_utf8_lossy(seed));
            if let Ok(mut v) = serde_json::from_str::<Value>(&text) {
                for _ in 0..rounds {
                    mutate_json(rng, &mut v);
                }
                return serde_json::to_vec(&v).unwrap_or_default();
            }
            seed.clone()
        }
        ("obj", 0) => {
            let text = String::from_utf8_lossy(seed);
            let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
            for _ in 0..rounds {
                let i = rng.below(lines.len());
                let bad = [
                    "0",
                    "-999999",
                    "4294967296",
                    "99999999999999999999",
                    "nan",
                    "inf",
                    "-0",
                    "1/0/0",
                    "//",
                    "1e39",
                ];
                let tok = bad[rng.below(bad.len())];
                lines[i] = match rng.below(3) {
                    0 => format!("f 1 2 {tok}"),
                    1 => format!("v {tok} 0 0"),
                    _ => format!("f {tok} {tok} {tok} {tok}"),
                };
            }
            lines.join("\n").into_bytes()
        }
        _ => {
            let mut b = seed.clone();
            for _ in 0..rounds {
                mutate_bytes(rng, &mut b, other);
            }
            b
        }
    }
}

/// Fuzzes one loader for `n` inputs; panics listing every crashing or slow input.
fn fuzz(kind: &str, ext: &'static str, n: usize, seed: u64) {
    let long = n > 5000;
    let seeds = seeds(kind, long);
    let check: Box<Check> = match kind {
        "pattern" => Box::new(pattern_check),
        _ => Box::new(mesh_check(ext)),
    };
    let mut rng = Rng(seed);
    let mut t = Tally::default();
    let t0 = Instant::now();
    // the unmutated seeds load
    for s in &seeds {
        try_one(&mut t, kind, ext, s, &*check);
    }
    assert!(
        t.panics.is_empty(),
        "{kind}: a seed panicked: {:?}",
        t.panics
    );
    for _ in 0..n {
        let input = make_input(&mut rng, kind, &seeds);
        try_one(&mut t, kind, ext, &input, &*check);
    }
    println!(
        "fuzz {kind}: {} inputs tried ({} seeds), {} ok, {} errors, {} panics, {} slow, {:.1} s",
        t.tried,
        seeds.len(),
        t.ok,
        t.err,
        t.panics.len(),
        t.slow.len(),
        t0.elapsed().as_secs_f64()
    );
    assert!(
        t.panics.is_empty(),
        "{kind}: {} panics: {:#?}",
        t.panics.len(),
        t.panics
    );
    assert!(
        t.slow.is_empty(),
        "{kind}: slow inputs (> {SLOW:?}): {:#?}",
        t.slow
    );
}

#[test]
fn fuzz_glb() {
    fuzz("glb", "glb", iters(), 0x9e37_79b9_7f4a_7c15);
}

#[test]
fn fuzz_obj() {
    fuzz("obj", "obj", iters(), 0xd1b5_4a32_d192_ed03);
}

#[test]
fn fuzz_pattern() {
    fuzz("pattern", "json", iters(), 0x8cb9_2ba7_2f3d_8dd7);
}

/// Every saved crashing input loads without a panic now.
#[test]
fn regressions_do_not_panic() {
    let dir = root().join("tests/fuzz_regressions");
    let Ok(rd) = std::fs::read_dir(&dir) else {
        return;
    };
    for e in rd.flatten() {
        let p = e.path();
        let data = std::fs::read(&p).expect("read regression");
        let ext = p
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("")
            .to_string();
        let r = catch_unwind(AssertUnwindSafe(|| match ext.as_str() {
            "json" => pattern_check(&data),
            _ => mesh_check(&ext)(&data),
        }));
        assert!(r.is_ok(), "{} panics", p.display());
    }
}

/// A glTF whose accessor declares billions of elements without data fails without allocating
/// them (it would abort the process, not panic).
#[test]
fn absurd_counts_fail_before_allocating() {
    let (mut json, bin) = glb_split(&small_glb()).expect("split");
    json["accessors"][0]["count"] = serde_json::json!(4_000_000_000u64);
    if let Some(a) = json["accessors"][0].as_object_mut() {
        a.remove("bufferView");
    }
    let glb = glb_join(&json, &bin, &mut Rng(1), false);
    let e = load_mesh_bytes(Path::new("absurd.glb"), &glb, Units::M).expect_err("must fail");
    assert!(e.to_string().contains("absurd.glb"), "{e}");
    let mut json2 = json.clone();
    json2["buffers"][0]["byteLength"] = serde_json::json!(1u64 << 40);
    let glb = glb_join(&json2, &bin, &mut Rng(1), false);
    assert!(load_mesh_bytes(Path::new("huge-buffer.glb"), &glb, Units::M).is_err());
}

/// A pattern in the wrong unit (panels kilometres wide) is refused before meshing.
#[test]
fn oversized_pattern_is_an_error_not_a_hang() {
    let path = root().join("garments/skirt.json");
    let mut v: Value = serde_json::from_slice(&std::fs::read(&path).expect("skirt")).expect("json");
    v["properties"]["units_in_meter"] = serde_json::json!(1e-3);
    let text = serde_json::to_string(&v).expect("json");
    let t0 = Instant::now();
    let e = pattern_check(text.as_bytes()).expect_err("must be refused");
    assert!(e.contains("particles"), "{e}");
    assert!(t0.elapsed() < SLOW);
}

/// Regression (fuzz_pattern aborted with a 288 PB allocation in `wrap::wrap_family`): a panel
/// translated a million kilometres away made the wrap bin its family over that span.
#[test]
fn far_translated_panel_does_not_abort() {
    let path = root().join("garments/skirt.json");
    let mut v: Value = serde_json::from_slice(&std::fs::read(&path).expect("skirt")).expect("json");
    v["pattern"]["panels"]["skirt_back"]["translation"] = serde_json::json!([-34.0, 1e11, -17.0]);
    let text = serde_json::to_string(&v).expect("json");
    let t0 = Instant::now();
    let r = catch_unwind(AssertUnwindSafe(|| pattern_check(text.as_bytes())));
    assert!(r.is_ok(), "panicked");
    assert!(t0.elapsed() < SLOW);
}
