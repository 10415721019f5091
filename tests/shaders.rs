//! Every shader the pipelines load (`tryon::gpu::shaders::ALL`, assembled from `shaders/` and
//! its shared snippets) parses and validates with naga (no GPU needed) and has the
//! `vs_main`/`fs_main` (or compute `cs_main`) entry points the pipelines ask for; every file
//! under `shaders/` is one of them or a snippet they use; and each uniform struct has the size
//! and member offsets of the `#[repr(C)]` Rust struct uploaded into it (`src/gpu/gpu_data.rs`).

use naga::valid::{Capabilities, ValidationFlags, Validator};
use std::mem::{offset_of, size_of};
use tryon::gpu::gpu_data::{BakeUniforms, MaterialUniforms, UiUniforms, ViewUniforms};
use tryon::gpu::shaders::{ShaderSource, ALL};

fn parse(s: &ShaderSource) -> naga::Module {
    let src = s.text();
    let module = naga::front::wgsl::parse_str(&src)
        .unwrap_or_else(|e| panic!("{}: {}", s.name, e.emit_to_string(&src)));
    Validator::new(ValidationFlags::all(), Capabilities::default())
        .validate(&module)
        .unwrap_or_else(|e| panic!("{}: {}", s.name, e.emit_to_string(&src)));
    module
}

#[test]
fn every_shader_validates() {
    for s in &ALL {
        let module = parse(s);
        let names: Vec<&str> = module
            .entry_points
            .iter()
            .map(|e| e.name.as_str())
            .collect();
        let render = names.contains(&"vs_main") && names.contains(&"fs_main");
        let compute = names.contains(&"cs_main");
        assert!(render || compute, "{}: entry points {names:?}", s.name);
        eprintln!("{}: ok {names:?}", s.name);
    }
}

#[test]
fn every_shader_file_is_loaded() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let list = |d: &std::path::Path| -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .unwrap_or_else(|e| panic!("{}: {e}", d.display()))
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "wgsl"))
            .filter_map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
            .collect();
        v.sort();
        v
    };
    let mut loaded: Vec<String> = ALL.iter().map(|s| s.name.to_string()).collect();
    loaded.sort();
    assert_eq!(
        list(&dir),
        loaded,
        "shaders/*.wgsl against gpu::shaders::ALL"
    );
    let mut used: Vec<String> = ALL
        .iter()
        .flat_map(|s| s.snippets.iter().map(|(n, _)| n.to_string()))
        .collect();
    used.sort();
    used.dedup();
    assert_eq!(
        list(&dir.join("include")),
        used,
        "shaders/include/*.wgsl against the snippets the shaders use"
    );
    // the file text is what the pipelines compile
    for s in &ALL {
        let text = std::fs::read_to_string(dir.join(s.name)).expect("readable");
        assert_eq!(text, s.body, "{}", s.name);
    }
}

/// Size and `(member, offset)` list of the WGSL struct `name` in `module`.
fn wgsl_layout(module: &naga::Module, name: &str) -> Option<(u32, Vec<(String, u32)>)> {
    module.types.iter().find_map(|(_, ty)| match &ty.inner {
        naga::TypeInner::Struct { members, span } if ty.name.as_deref() == Some(name) => Some((
            *span,
            members
                .iter()
                .map(|m| (m.name.clone().unwrap_or_default(), m.offset))
                .collect(),
        )),
        _ => None,
    })
}

#[test]
fn uniform_structs_match_their_rust_twins() {
    type Layout = (&'static str, usize, Vec<(&'static str, usize)>);
    let view: Layout = (
        "View",
        size_of::<ViewUniforms>(),
        vec![
            ("clip_from_world", offset_of!(ViewUniforms, clip_from_world)),
            ("eye", offset_of!(ViewUniforms, eye)),
            ("light_dir", offset_of!(ViewUniforms, light_dir)),
            ("viewport", offset_of!(ViewUniforms, viewport)),
        ],
    );
    let material: Layout = (
        "Material",
        size_of::<MaterialUniforms>(),
        vec![
            ("front_color", offset_of!(MaterialUniforms, front_color)),
            ("back_color", offset_of!(MaterialUniforms, back_color)),
        ],
    );
    let bake: Layout = (
        "BakeUniforms",
        size_of::<BakeUniforms>(),
        vec![
            ("center", offset_of!(BakeUniforms, center)),
            ("params", offset_of!(BakeUniforms, params)),
        ],
    );
    let ui: Layout = (
        "UiUniforms",
        size_of::<UiUniforms>(),
        vec![("screen_size", offset_of!(UiUniforms, screen_size))],
    );
    let expected: Vec<(&str, Vec<&Layout>)> = vec![
        ("mesh.wgsl", vec![&view, &material]),
        ("lines.wgsl", vec![&view]),
        ("points.wgsl", vec![&view]),
        ("bake.wgsl", vec![&bake]),
        ("ui.wgsl", vec![&ui]),
    ];
    assert_eq!(expected.len(), ALL.len(), "a shader without a layout check");
    for (file, layouts) in expected {
        let s = ALL
            .iter()
            .find(|s| s.name == file)
            .unwrap_or_else(|| panic!("{file} is not loaded"));
        let module = parse(s);
        for (name, size, members) in layouts {
            let (span, got) =
                wgsl_layout(&module, name).unwrap_or_else(|| panic!("{file}: no struct {name}"));
            assert_eq!(span as usize, *size, "{file}: size of {name}");
            let want: Vec<(String, u32)> = members
                .iter()
                .map(|(m, o)| (m.to_string(), *o as u32))
                .collect();
            assert_eq!(got, want, "{file}: members and offsets of {name}");
        }
    }
}
