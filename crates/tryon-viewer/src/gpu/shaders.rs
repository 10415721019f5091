//! The WGSL sources of every pipeline, assembled at load from `shaders/`: shared snippets
//! (`shaders/include/`) are prepended to the shaders that use them, so a struct such as the
//! scene passes' `View` is written once. Pipelines and tests both take their source from here.

/// `shaders/include/view.wgsl`: the `View` uniform struct ([`super::gpu_data::ViewUniforms`])
/// and its binding (group 0, binding 0), shared by the scene passes.
pub const VIEW_SNIPPET: &str = include_str!("../../../../shaders/include/view.wgsl");

/// One pipeline's shader: its file under `shaders/` and the snippets it is assembled from.
#[derive(Debug, Clone, Copy)]
pub struct ShaderSource {
    /// File name under `shaders/`, e.g. `mesh.wgsl` (also the module's label).
    pub name: &'static str,
    /// Snippets prepended in order (files under `shaders/include/`, by name and text).
    pub snippets: &'static [(&'static str, &'static str)],
    /// The file's own text.
    pub body: &'static str,
}

impl ShaderSource {
    /// The whole module: snippets, then the body.
    pub fn text(&self) -> String {
        let mut s = String::new();
        for (_, snippet) in self.snippets {
            s.push_str(snippet);
            s.push('\n');
        }
        s.push_str(self.body);
        s
    }

    /// Compiles the module on `device`.
    pub fn module(&self, device: &wgpu::Device) -> wgpu::ShaderModule {
        device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(self.name),
            source: wgpu::ShaderSource::Wgsl(self.text().into()),
        })
    }
}

const VIEW: (&str, &str) = ("view.wgsl", VIEW_SNIPPET);

/// The lit mesh pass (avatar and cloth).
pub const MESH: ShaderSource = ShaderSource {
    name: "mesh.wgsl",
    snippets: &[VIEW],
    body: include_str!("../../../../shaders/mesh.wgsl"),
};

/// The line pass (grid, wireframe).
pub const LINES: ShaderSource = ShaderSource {
    name: "lines.wgsl",
    snippets: &[VIEW],
    body: include_str!("../../../../shaders/lines.wgsl"),
};

/// The particle-dot pass.
pub const POINTS: ShaderSource = ShaderSource {
    name: "points.wgsl",
    snippets: &[VIEW],
    body: include_str!("../../../../shaders/points.wgsl"),
};

/// The body-map bake pass.
pub const BAKE: ShaderSource = ShaderSource {
    name: "bake.wgsl",
    snippets: &[],
    body: include_str!("../../../../shaders/bake.wgsl"),
};

/// The panel pass (egui's triangles).
pub const UI: ShaderSource = ShaderSource {
    name: "ui.wgsl",
    snippets: &[],
    body: include_str!("../../../../shaders/ui.wgsl"),
};

/// Every shader a pipeline loads.
pub const ALL: [ShaderSource; 5] = [MESH, LINES, POINTS, BAKE, UI];
