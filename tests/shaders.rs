//! Every `shaders/*.wgsl` parses and validates with naga (no GPU needed), and has the
//! `vs_main`/`fs_main` (or compute `cs_main`) entry points the pipelines ask for.

use naga::valid::{Capabilities, ValidationFlags, Validator};

#[test]
fn every_shader_validates() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .expect("shaders/ exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "wgsl"))
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no shaders in {}", dir.display());
    for path in &files {
        let src = std::fs::read_to_string(path).expect("readable");
        let module = naga::front::wgsl::parse_str(&src)
            .unwrap_or_else(|e| panic!("{}: {}", path.display(), e.emit_to_string(&src)));
        Validator::new(ValidationFlags::all(), Capabilities::default())
            .validate(&module)
            .unwrap_or_else(|e| panic!("{}: {}", path.display(), e.emit_to_string(&src)));
        let names: Vec<&str> = module
            .entry_points
            .iter()
            .map(|e| e.name.as_str())
            .collect();
        let render = names.contains(&"vs_main") && names.contains(&"fs_main");
        let compute = names.contains(&"cs_main");
        assert!(
            render || compute,
            "{}: entry points {names:?}",
            path.display()
        );
        eprintln!(
            "{}: ok {names:?}",
            path.file_name().unwrap_or_default().to_string_lossy()
        );
    }
}
