//! Scene renderer: the avatar, the cloth (two-sided, distinct front/back colours), an optional
//! wireframe overlay and particle dots, and a ground grid, seen through an [`OrbitCamera`].
//!
//! Long-lived objects (pipelines, layouts, materials) live in [`ScenePipelines`], compiled once
//! per device, colour format and sample count and shared by every view ([`Gpu`] keeps them);
//! a [`SceneRenderer`] holds one view's draw data (its view uniforms, the avatar's and the
//! cloth's buffers), uploaded with [`SceneRenderer::set_avatar`] and
//! [`SceneRenderer::set_cloth`]. The same renderer draws into the app's lane textures and into
//! offscreen targets ([`render_offscreen`]).

use super::gpu_data::{LineVertex, MaterialUniforms, MeshVertex, PointInstance, ViewUniforms};
use super::{read_texture, Gpu, GpuError};
use crate::mesh::{Aabb, TriMesh};
use glam::{Mat4, Vec3};
use std::sync::Arc;
use wgpu::util::DeviceExt;

/// Depth buffer format of every scene pass.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// Colour format of offscreen renders (sRGB: shaders output linear colour).
pub const OFFSCREEN_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;

/// Largest on-screen size, pixels, of the cells of the avatar level the viewer draws
/// ([`super::lod`]). Silhouette error is far below this: a chord of 8 px across a 5 cm-radius
/// arm seen at 400 px/m strays 0.5 px from the arc.
pub const DISPLAY_LOD_CELL_PX: f32 = 8.0;

/// Background clear colour (linear).
const BACKGROUND: wgpu::Color = wgpu::Color {
    r: 0.16,
    g: 0.17,
    b: 0.19,
    a: 1.0,
};

/// Linear RGB material colours.
const AVATAR_COLOR: [f32; 4] = [0.42, 0.34, 0.29, 1.0];
const CLOTH_FRONT: [f32; 4] = [0.10, 0.32, 0.72, 1.0];
const CLOTH_BACK: [f32; 4] = [0.85, 0.55, 0.12, 1.0];
const PARTICLE_COLOR: [f32; 4] = [0.02, 0.02, 0.03, 1.0];
const COLLIDING_COLOR: [f32; 4] = [0.95, 0.08, 0.05, 1.0];
const WIRE_COLOR: [f32; 4] = [0.0, 0.0, 0.0, 0.3];

/// An orbiting perspective camera around a target point (Y up).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct OrbitCamera {
    /// Angle around +Y, radians; 0 looks from +Z (the body's front) towards -Z.
    pub yaw: f32,
    /// Elevation, radians, within ±1.5.
    pub pitch: f32,
    /// Distance from the target, metres.
    pub distance: f32,
    /// Point looked at, metres.
    pub target: Vec3,
    /// Vertical field of view, radians.
    pub fov_y: f32,
}

impl Default for OrbitCamera {
    fn default() -> Self {
        OrbitCamera {
            yaw: 0.45,
            pitch: 0.12,
            distance: 3.0,
            target: Vec3::new(0.0, 1.0, 0.0),
            fov_y: 35f32.to_radians(),
        }
    }
}

impl OrbitCamera {
    /// Camera position, metres.
    pub fn eye(&self) -> Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        self.target + self.distance * Vec3::new(cp * sy, sp, cp * cy)
    }

    /// Clip-from-world matrix (wgpu depth 0..1) for a viewport of `aspect` = width / height.
    pub fn clip_from_world(&self, aspect: f32) -> Mat4 {
        let aspect = if aspect.is_finite() && aspect > 0.0 {
            aspect
        } else {
            1.0
        };
        let near = (self.distance * 0.02).max(1e-3);
        let far = self.distance * 10.0 + 10.0;
        let proj = glam::camera::rh::proj::directx::perspective(self.fov_y, aspect, near, far);
        let view = glam::camera::rh::view::look_at_mat4(self.eye(), self.target, Vec3::Y);
        proj * view
    }

    /// Keeps the current angles and moves target and distance so `aabb` fills the view.
    pub fn frame(&mut self, aabb: &Aabb, aspect: f32) {
        if !aabb.is_valid() {
            return;
        }
        let size = aabb.size().max(Vec3::splat(1e-3));
        let aspect = if aspect.is_finite() && aspect > 0.0 {
            aspect
        } else {
            1.0
        };
        let t = (0.5 * self.fov_y).tan();
        let horizontal = 0.5 * size.x.max(size.z) / (t * aspect);
        let vertical = 0.5 * size.y / t;
        self.target = aabb.center();
        self.distance = 1.12 * horizontal.max(vertical) + 0.5 * size.x.max(size.z);
    }

    /// Rotates by a mouse drag of `(dx, dy)` pixels.
    pub fn orbit(&mut self, dx: f32, dy: f32) {
        self.yaw -= dx * 0.008;
        self.pitch = (self.pitch + dy * 0.008).clamp(-1.5, 1.5);
    }

    /// Moves the target in the view plane by a drag of `(dx, dy)` pixels in a `height_px` view.
    pub fn pan(&mut self, dx: f32, dy: f32, height_px: f32) {
        let eye = self.eye();
        let fwd = (self.target - eye).normalize_or(Vec3::NEG_Z);
        let right = fwd.cross(Vec3::Y).normalize_or(Vec3::X);
        let up = right.cross(fwd);
        let m_per_px = 2.0 * self.distance * (0.5 * self.fov_y).tan() / height_px.max(1.0);
        self.target += (-dx * right + dy * up) * m_per_px;
    }

    /// Multiplies the distance by `factor` (> 1 moves away), within 5 cm .. 100 m.
    pub fn zoom(&mut self, factor: f32) {
        if factor.is_finite() && factor > 0.0 {
            self.distance = (self.distance * factor).clamp(0.05, 100.0);
        }
    }
}

/// What to draw besides the surfaces.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct RenderOptions {
    /// Draw the avatar.
    pub avatar: bool,
    /// Draw the cloth surface.
    pub cloth: bool,
    /// Cloth wireframe overlay.
    pub wireframe: bool,
    /// Cloth particles as dots (colliding ones red).
    pub particles: bool,
    /// Ground grid under the avatar.
    pub grid: bool,
    /// Dot radius in pixels.
    pub point_radius_px: f32,
    /// Colour the cloth by its stretch strain (the app computes the tints; see
    /// [`SceneRenderer::set_cloth_tints`]).
    pub strain: bool,
    /// The garment's colour (sRGB), or None for the two-tone default (blue front, orange back).
    pub cloth_color: Option<[u8; 3]>,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            avatar: true,
            cloth: true,
            wireframe: false,
            particles: false,
            grid: true,
            point_radius_px: 2.5,
            strain: false,
            cloth_color: None,
        }
    }
}

/// The cloth as the renderer needs it for one frame.
#[derive(Debug, Clone, Copy)]
pub struct ClothDraw<'a> {
    /// Particle positions, metres.
    pub positions: &'a [Vec3],
    /// Triangles (indices into `positions`), counter-clockwise seen from the front side.
    pub triangles: &'a [[u32; 3]],
    /// Per particle: in contact with the body this frame (may be empty).
    pub colliding: &'a [bool],
}

/// A whole scene for one-shot offscreen renders.
#[derive(Debug, Clone, Copy, Default)]
pub struct Scene<'a> {
    /// The body.
    pub avatar: Option<&'a TriMesh>,
    /// The cloth.
    pub cloth: Option<ClothDraw<'a>>,
    /// What to draw.
    pub options: RenderOptions,
}

/// Bounding box of everything in `scene` (EMPTY when it holds nothing).
pub fn scene_bounds(scene: &Scene<'_>) -> Aabb {
    let mut b = Aabb::EMPTY;
    if let Some(a) = scene.avatar {
        let ab = a.aabb();
        if ab.is_valid() {
            b.grow(ab.min);
            b.grow(ab.max);
        }
    }
    if let Some(c) = scene.cloth {
        for p in c.positions.iter().filter(|p| p.is_finite()) {
            b.grow(*p);
        }
    }
    b
}

/// Index/vertex buffers of one uploaded mesh.
#[derive(Debug)]
struct GpuMesh {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
    vertex_capacity: usize,
    index_capacity: usize,
}

/// A line list.
#[derive(Debug)]
struct GpuLines {
    vertices: wgpu::Buffer,
    count: u32,
    capacity: usize,
}

/// Colour (multisampled or not) and depth attachments of one size.
#[derive(Debug)]
pub struct RenderTargets {
    /// Multisampled colour, resolved into the caller's view (None when sample count is 1).
    pub msaa: Option<wgpu::TextureView>,
    /// Depth buffer.
    pub depth: wgpu::TextureView,
    /// Width, height in pixels.
    pub size: (u32, u32),
    /// Samples per pixel.
    pub sample_count: u32,
}

impl RenderTargets {
    /// Attachments for a `width × height` view of `format` at `sample_count` samples.
    pub fn new(
        gpu: &Gpu,
        format: wgpu::TextureFormat,
        sample_count: u32,
        width: u32,
        height: u32,
    ) -> RenderTargets {
        let size = wgpu::Extent3d {
            width: width.max(1),
            height: height.max(1),
            depth_or_array_layers: 1,
        };
        let make = |label, format| {
            gpu.device
                .create_texture(&wgpu::TextureDescriptor {
                    label: Some(label),
                    size,
                    mip_level_count: 1,
                    sample_count,
                    dimension: wgpu::TextureDimension::D2,
                    format,
                    usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
                    view_formats: &[],
                })
                .create_view(&wgpu::TextureViewDescriptor::default())
        };
        RenderTargets {
            msaa: (sample_count > 1).then(|| make("scene msaa colour", format)),
            depth: make("scene depth", DEPTH_FORMAT),
            size: (size.width, size.height),
            sample_count,
        }
    }
}

/// Largest of 4 and 1 samples that `format` supports for rendering on this adapter (at most `want`).
pub fn supported_samples(gpu: &Gpu, format: wgpu::TextureFormat, want: u32) -> u32 {
    let ok = |f: wgpu::TextureFormat, n| {
        gpu.adapter
            .get_texture_format_features(f)
            .flags
            .sample_count_supported(n)
    };
    if want >= 4 && ok(format, 4) && ok(DEPTH_FORMAT, 4) {
        4
    } else {
        1
    }
}

/// The long-lived part of the scene passes: pipelines, bind group layouts and materials for one
/// colour format and sample count. Compiled once per device and shared by every
/// [`SceneRenderer`] drawing to that format (see [`ScenePipelines::shared`]).
#[derive(Debug)]
pub struct ScenePipelines {
    format: wgpu::TextureFormat,
    sample_count: u32,
    /// The avatar: a closed body, so back faces are culled (half the triangles rasterised).
    avatar_pipeline: wgpu::RenderPipeline,
    /// Open meshes: both sides are seen.
    cloth_pipeline: wgpu::RenderPipeline,
    /// The cloth: both sides, with the per-vertex tint buffer (garment colour, strain).
    tinted_pipeline: wgpu::RenderPipeline,
    lines_pipeline: wgpu::RenderPipeline,
    points_pipeline: wgpu::RenderPipeline,
    view_layout: wgpu::BindGroupLayout,
    avatar_material: wgpu::BindGroup,
    cloth_material: wgpu::BindGroup,
}

/// One view's draw data (view uniforms, avatar, grid, cloth, wireframe, particles) and the shared
/// pipelines it is drawn with.
#[derive(Debug)]
pub struct SceneRenderer {
    pipelines: Arc<ScenePipelines>,
    view_buffer: wgpu::Buffer,
    view_group: wgpu::BindGroup,
    /// The avatar's levels of detail, `(cell size in metres, mesh)`, finest (the mesh itself)
    /// first.
    avatar: Vec<(f32, GpuMesh)>,
    /// Bounding box of the avatar, metres.
    avatar_bounds: Aabb,
    /// Largest on-screen size in pixels of a level's cells (None: the full mesh only).
    lod_max_cell_px: Option<f32>,
    /// Triangles of the level the last render drew.
    avatar_drawn_triangles: u32,
    /// The avatar is a closed, consistently outward-wound surface: its back faces are never
    /// seen and are culled.
    avatar_closed: bool,
    grid: Option<GpuLines>,
    cloth: Option<GpuMesh>,
    /// Per-vertex cloth tints (sRGB, alpha = weight), vertex buffer slot 1 of the cloth, and
    /// its capacity in vertices.
    tints: Option<(wgpu::Buffer, usize)>,
    /// The tints [`Self::set_cloth`] uploads with the next cloth (empty: none).
    pending_tints: Vec<[u8; 4]>,
    wire: Option<GpuLines>,
    points: Option<(wgpu::Buffer, u32, usize)>,
    /// Cloth triangles the wireframe was built from (rebuilt only when they change).
    wire_source: Vec<[u32; 3]>,
    /// Unique edges of `wire_source`.
    wire_edges: Vec<(u32, u32)>,
    /// The last cloth's particle positions (metres) and contact flags, for the overlays.
    overlay_positions: Vec<Vec3>,
    overlay_colliding: Vec<bool>,
    /// The wireframe / particle buffers predate the last cloth.
    wire_stale: bool,
    points_stale: bool,
}

impl ScenePipelines {
    /// The pipelines for colour `format` at `sample_count` samples on `gpu`'s device: compiled
    /// on first use, then the same ones for every caller.
    pub fn shared(
        gpu: &Gpu,
        format: wgpu::TextureFormat,
        sample_count: u32,
    ) -> Result<Arc<ScenePipelines>, GpuError> {
        let mut cache = gpu
            .scene_pipelines
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        if let Some(p) = cache
            .iter()
            .find(|p| p.format == format && p.sample_count == sample_count)
        {
            return Ok(p.clone());
        }
        let p = Arc::new(gpu.scoped("scene pipeline creation", || {
            Self::build(gpu, format, sample_count)
        })?);
        cache.push(p.clone());
        Ok(p)
    }

    /// Samples per pixel the pipelines were built for.
    pub fn sample_count(&self) -> u32 {
        self.sample_count
    }

    /// Colour format the pipelines draw to.
    pub fn format(&self) -> wgpu::TextureFormat {
        self.format
    }

    fn build(gpu: &Gpu, format: wgpu::TextureFormat, sample_count: u32) -> ScenePipelines {
        let device = &gpu.device;
        let uniform_entry = |visibility| wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let view_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("scene view layout"),
            entries: &[uniform_entry(
                wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT,
            )],
        });
        let material_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("scene material layout"),
            entries: &[uniform_entry(wgpu::ShaderStages::FRAGMENT)],
        });
        let mesh_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("mesh pipeline layout"),
            bind_group_layouts: &[Some(&view_layout), Some(&material_layout)],
            immediate_size: 0,
        });
        let view_only_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("view-only pipeline layout"),
            bind_group_layouts: &[Some(&view_layout)],
            immediate_size: 0,
        });
        let mesh_shader = super::shaders::MESH.module(device);
        let lines_shader = super::shaders::LINES.module(device);
        let points_shader = super::shaders::POINTS.module(device);
        let depth = |write: bool| {
            Some(wgpu::DepthStencilState {
                format: DEPTH_FORMAT,
                depth_write_enabled: Some(write),
                depth_compare: Some(wgpu::CompareFunction::LessEqual),
                stencil: Default::default(),
                bias: Default::default(),
            })
        };
        let multisample = wgpu::MultisampleState {
            count: sample_count,
            mask: !0,
            alpha_to_coverage_enabled: false,
        };
        let target = |blend| {
            [Some(wgpu::ColorTargetState {
                format,
                blend,
                write_mask: wgpu::ColorWrites::ALL,
            })]
        };
        let mesh_attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3];
        let color_attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x4];
        let opaque = target(None);
        let tint_attrs = wgpu::vertex_attr_array![2 => Unorm8x4];
        let mesh_buffer = Some(wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<MeshVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &mesh_attrs,
        });
        let tint_buffer = Some(wgpu::VertexBufferLayout {
            array_stride: 4,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &tint_attrs,
        });
        let untinted = [mesh_buffer.clone()];
        let tinted = [mesh_buffer, tint_buffer];
        let mesh_pipeline =
            |label, cull_mode, entry, buffers: &[Option<wgpu::VertexBufferLayout>]| {
                device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                    label: Some(label),
                    layout: Some(&mesh_layout),
                    vertex: wgpu::VertexState {
                        module: &mesh_shader,
                        entry_point: Some(entry),
                        compilation_options: Default::default(),
                        buffers,
                    },
                    primitive: wgpu::PrimitiveState {
                        topology: wgpu::PrimitiveTopology::TriangleList,
                        front_face: wgpu::FrontFace::Ccw,
                        cull_mode,
                        ..Default::default()
                    },
                    depth_stencil: depth(true),
                    multisample,
                    fragment: Some(wgpu::FragmentState {
                        module: &mesh_shader,
                        entry_point: Some("fs_main"),
                        compilation_options: Default::default(),
                        targets: &opaque,
                    }),
                    multiview_mask: None,
                    cache: None,
                })
            };
        let avatar_pipeline = mesh_pipeline(
            "avatar pipeline",
            Some(wgpu::Face::Back),
            "vs_main",
            &untinted,
        );
        let cloth_pipeline = mesh_pipeline("two-sided pipeline", None, "vs_main", &untinted);
        let tinted_pipeline = mesh_pipeline("cloth pipeline", None, "vs_tinted", &tinted);
        let blended = target(Some(wgpu::BlendState::ALPHA_BLENDING));
        let lines_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("lines pipeline"),
            layout: Some(&view_only_layout),
            vertex: wgpu::VertexState {
                module: &lines_shader,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<LineVertex>() as u64,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &color_attrs,
                })],
            },
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::LineList,
                ..Default::default()
            },
            depth_stencil: depth(false),
            multisample,
            fragment: Some(wgpu::FragmentState {
                module: &lines_shader,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &blended,
            }),
            multiview_mask: None,
            cache: None,
        });
        let points_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("points pipeline"),
            layout: Some(&view_only_layout),
            vertex: wgpu::VertexState {
                module: &points_shader,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<PointInstance>() as u64,
                    step_mode: wgpu::VertexStepMode::Instance,
                    attributes: &color_attrs,
                })],
            },
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::TriangleList,
                ..Default::default()
            },
            depth_stencil: depth(true),
            multisample,
            fragment: Some(wgpu::FragmentState {
                module: &points_shader,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &opaque,
            }),
            multiview_mask: None,
            cache: None,
        });
        let material = |label, front, back| {
            let buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytemuck::bytes_of(&MaterialUniforms {
                    front_color: front,
                    back_color: back,
                }),
                usage: wgpu::BufferUsages::UNIFORM,
            });
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some(label),
                layout: &material_layout,
                entries: &[wgpu::BindGroupEntry {
                    binding: 0,
                    resource: buf.as_entire_binding(),
                }],
            })
        };
        ScenePipelines {
            format,
            sample_count,
            avatar_pipeline,
            cloth_pipeline,
            tinted_pipeline,
            lines_pipeline,
            points_pipeline,
            view_layout,
            avatar_material: material("avatar material", AVATAR_COLOR, AVATAR_COLOR),
            cloth_material: material("cloth material", CLOTH_FRONT, CLOTH_BACK),
        }
    }
}

impl SceneRenderer {
    /// A view drawing to colour `format` at `sample_count` samples per pixel, with the device's
    /// shared pipelines for them (compiled on first use).
    pub fn new(
        gpu: &Gpu,
        format: wgpu::TextureFormat,
        sample_count: u32,
    ) -> Result<SceneRenderer, GpuError> {
        Ok(Self::with_pipelines(
            gpu,
            ScenePipelines::shared(gpu, format, sample_count)?,
        ))
    }

    /// A view drawing with `pipelines`.
    pub fn with_pipelines(gpu: &Gpu, pipelines: Arc<ScenePipelines>) -> SceneRenderer {
        let view_buffer = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("scene view uniforms"),
            size: std::mem::size_of::<ViewUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let view_group = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("scene view bind group"),
            layout: &pipelines.view_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: view_buffer.as_entire_binding(),
            }],
        });
        SceneRenderer {
            pipelines,
            view_buffer,
            view_group,
            avatar: Vec::new(),
            avatar_bounds: Aabb::EMPTY,
            lod_max_cell_px: Some(DISPLAY_LOD_CELL_PX),
            avatar_drawn_triangles: 0,
            avatar_closed: false,
            grid: None,
            cloth: None,
            tints: None,
            pending_tints: Vec::new(),
            wire: None,
            points: None,
            wire_source: Vec::new(),
            wire_edges: Vec::new(),
            overlay_positions: Vec::new(),
            overlay_colliding: Vec::new(),
            wire_stale: false,
            points_stale: false,
        }
    }

    /// The shared pipelines this view draws with.
    pub fn pipelines(&self) -> &Arc<ScenePipelines> {
        &self.pipelines
    }

    /// Samples per pixel the pipelines were built for.
    pub fn sample_count(&self) -> u32 {
        self.pipelines.sample_count
    }

    /// Uploads the avatar (None clears it) with its display levels of detail ([`super::lod`]),
    /// and rebuilds the ground grid under it.
    pub fn set_avatar(&mut self, gpu: &Gpu, avatar: Option<&TriMesh>) {
        self.avatar.clear();
        self.avatar_closed = false;
        let Some(mesh) = avatar.filter(|m| !m.triangles.is_empty()) else {
            self.grid = Some(grid_lines(gpu, 0.0, Vec3::ZERO));
            return;
        };
        let levels = if self.lod_max_cell_px.is_some() {
            super::lod::levels(mesh)
        } else {
            vec![(0.0, mesh.clone())]
        };
        for (cell_m, m) in &levels {
            let vertices: Vec<MeshVertex> = m
                .positions
                .iter()
                .enumerate()
                .map(|(i, p)| MeshVertex {
                    position: p.to_array(),
                    normal: m.normals.get(i).copied().unwrap_or(Vec3::Y).to_array(),
                })
                .collect();
            let n = vertices.len() as u32;
            let indices: Vec<u32> = m
                .triangles
                .iter()
                .filter(|t| t.iter().all(|&i| i < n))
                .flatten()
                .copied()
                .collect();
            if let Some(g) = upload_mesh(gpu, "avatar", &vertices, &indices) {
                self.avatar.push((*cell_m, g));
            }
        }
        self.avatar_closed = closed_and_outward(mesh);
        let b = mesh.aabb();
        self.avatar_bounds = b;
        self.grid = Some(grid_lines(gpu, b.min.y, b.center()));
    }

    /// Display levels of detail of the avatar: drawn coarse enough that its cells are at most
    /// `max_cell_px` pixels on screen (None: always the full mesh, as offscreen renders do).
    /// Takes effect at the next [`Self::set_avatar`].
    pub fn set_lod(&mut self, max_cell_px: Option<f32>) {
        self.lod_max_cell_px = max_cell_px.filter(|v| v.is_finite() && *v > 0.0);
    }

    /// Triangles of the avatar level drawn by the last [`Self::render`] (0 before any).
    pub fn avatar_triangles_drawn(&self) -> u32 {
        self.avatar_drawn_triangles
    }

    /// Per-vertex tints for the next [`Self::set_cloth`]: sRGB colour and, in alpha, how much
    /// of it replaces the cloth's material colour (0: none, 255: all); one per particle, else
    /// (and by default) no tint.
    pub fn set_cloth_tints(&mut self, tints: Vec<[u8; 4]>) {
        self.pending_tints = tints;
    }

    /// Uploads this frame's cloth (None clears it); buffers are reused while sizes allow. The
    /// wireframe and particle overlays are built by the next [`Self::render`] that draws them.
    pub fn set_cloth(&mut self, gpu: &Gpu, cloth: Option<ClothDraw<'_>>) {
        let Some(c) = cloth.filter(|c| !c.positions.is_empty()) else {
            self.cloth = None;
            self.wire = None;
            self.points = None;
            self.wire_source.clear();
            self.wire_edges.clear();
            self.overlay_positions.clear();
            self.overlay_colliding.clear();
            return;
        };
        let n = c.positions.len() as u32;
        let tris: Vec<[u32; 3]> = c
            .triangles
            .iter()
            .filter(|t| t.iter().all(|&i| i < n))
            .copied()
            .collect();
        let normals = vertex_normals(c.positions, &tris);
        let vertices: Vec<MeshVertex> = c
            .positions
            .iter()
            .zip(&normals)
            .map(|(p, n)| MeshVertex {
                position: p.to_array(),
                normal: n.to_array(),
            })
            .collect();
        let indices: Vec<u32> = tris.iter().flatten().copied().collect();
        // mesh: reuse the buffers when they are large enough
        match &mut self.cloth {
            Some(m) if m.vertex_capacity >= vertices.len() && m.index_capacity >= indices.len() => {
                gpu.queue
                    .write_buffer(&m.vertices, 0, bytemuck::cast_slice(&vertices));
                if self.wire_source != tris {
                    gpu.queue
                        .write_buffer(&m.indices, 0, bytemuck::cast_slice(&indices));
                }
                m.index_count = indices.len() as u32;
            }
            _ => self.cloth = upload_mesh(gpu, "cloth", &vertices, &indices),
        }
        // tints: one per vertex, zero (no tint) when none were given for this cloth
        let zero;
        let tints: &[[u8; 4]] = if self.pending_tints.len() == vertices.len() {
            &self.pending_tints
        } else {
            zero = vec![[0u8; 4]; vertices.len()];
            &zero
        };
        match &self.tints {
            Some((buf, cap)) if *cap >= tints.len() => {
                gpu.queue.write_buffer(buf, 0, bytemuck::cast_slice(tints))
            }
            _ => {
                let buf = gpu
                    .device
                    .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                        label: Some("cloth tints"),
                        contents: bytemuck::cast_slice(tints),
                        usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                    });
                self.tints = Some((buf, tints.len()));
            }
        }
        // wireframe: unique edges, rebuilt when the triangles change; the overlays' vertices
        // are built when they are drawn (most frames draw neither)
        if self.wire_source != tris {
            self.wire_edges = unique_edges(&tris);
            self.wire_source = tris;
            self.wire = None;
        }
        self.overlay_positions.clear();
        self.overlay_positions.extend_from_slice(c.positions);
        self.overlay_colliding.clear();
        self.overlay_colliding.extend_from_slice(c.colliding);
        self.wire_stale = true;
        self.points_stale = true;
    }

    /// Uploads the wireframe and particle vertices of the last [`Self::set_cloth`] when
    /// `options` draws them and they are out of date.
    fn refresh_overlays(&mut self, gpu: &Gpu, options: &RenderOptions) {
        let positions = &self.overlay_positions;
        if options.wireframe && self.wire_stale {
            self.wire_stale = false;
            let lines: Vec<LineVertex> = self
                .wire_edges
                .iter()
                .flat_map(|&(a, b)| [a, b])
                .map(|i| LineVertex {
                    position: positions[i as usize].to_array(),
                    color: WIRE_COLOR,
                })
                .collect();
            write_lines(gpu, &mut self.wire, "cloth wireframe", &lines);
        }
        if options.particles && self.points_stale {
            self.points_stale = false;
            let inst: Vec<PointInstance> = positions
                .iter()
                .enumerate()
                .map(|(i, p)| PointInstance {
                    position: p.to_array(),
                    color: if self.overlay_colliding.get(i).copied().unwrap_or(false) {
                        COLLIDING_COLOR
                    } else {
                        PARTICLE_COLOR
                    },
                })
                .collect();
            let bytes: &[u8] = bytemuck::cast_slice(&inst);
            match &mut self.points {
                Some((buf, count, cap)) if *cap >= inst.len() => {
                    gpu.queue.write_buffer(buf, 0, bytes);
                    *count = inst.len() as u32;
                }
                _ if inst.is_empty() => self.points = None,
                _ => {
                    let buf = gpu
                        .device
                        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                            label: Some("cloth particles"),
                            contents: bytes,
                            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                        });
                    self.points = Some((buf, inst.len() as u32, inst.len()));
                }
            }
        }
    }

    /// Records the scene into `encoder`: clears and draws into `targets`, resolving into
    /// `output` when multisampled (else drawing into it directly). `viewport` (x, y, width,
    /// height in pixels) restricts the 3D view to part of the target; None uses all of it.
    #[allow(clippy::too_many_arguments)]
    pub fn render(
        &mut self,
        gpu: &Gpu,
        encoder: &mut wgpu::CommandEncoder,
        output: &wgpu::TextureView,
        targets: &RenderTargets,
        camera: &OrbitCamera,
        options: &RenderOptions,
        viewport: Option<[f32; 4]>,
    ) {
        self.refresh_overlays(gpu, options);
        let full = [0.0, 0.0, targets.size.0 as f32, targets.size.1 as f32];
        let vp = viewport
            .filter(|v| {
                v[2] >= 1.0
                    && v[3] >= 1.0
                    && v[0] >= 0.0
                    && v[1] >= 0.0
                    && v[0] + v[2] <= full[2] + 0.5
                    && v[1] + v[3] <= full[3] + 0.5
            })
            .unwrap_or(full);
        let (w, h) = (
            vp[2].min(full[2] - vp[0]).max(1.0),
            vp[3].min(full[3] - vp[1]).max(1.0),
        );
        let eye = camera.eye();
        // key light from the upper front-left of the camera
        let light = (Vec3::new(0.0, 1.0, 0.0) * 1.4
            + (eye - camera.target).normalize_or(Vec3::Z)
            + Vec3::new(-0.4, 0.0, 0.0))
        .normalize_or(Vec3::Y);
        let uniforms = ViewUniforms {
            clip_from_world: camera.clip_from_world(w / h).to_cols_array_2d(),
            eye: eye.extend(1.0).to_array(),
            light_dir: light.extend(0.0).to_array(),
            viewport: [w, h, options.point_radius_px.max(0.5), 0.0],
        };
        gpu.queue
            .write_buffer(&self.view_buffer, 0, bytemuck::bytes_of(&uniforms));
        let (view, resolve) = match &targets.msaa {
            Some(m) => (m, Some(output)),
            None => (output, None),
        };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("scene pass"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: resolve,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(BACKGROUND),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &targets.depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_viewport(vp[0], vp[1], w, h, 0.0, 1.0);
        pass.set_bind_group(0, &self.view_group, &[]);
        let p = &*self.pipelines;
        let draw_mesh = |pass: &mut wgpu::RenderPass<'_>,
                         m: &GpuMesh,
                         pipeline: &wgpu::RenderPipeline,
                         mat: &wgpu::BindGroup| {
            if m.index_count == 0 {
                return;
            }
            pass.set_pipeline(pipeline);
            pass.set_bind_group(1, mat, &[]);
            pass.set_vertex_buffer(0, m.vertices.slice(..));
            pass.set_index_buffer(m.indices.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..m.index_count, 0, 0..1);
        };
        // the cloth first: it lies over the body, so the depth test then rejects the covered
        // body fragments before they are shaded
        if options.cloth {
            if let (Some(m), Some((tints, _))) = (&self.cloth, &self.tints) {
                if m.index_count > 0 {
                    pass.set_pipeline(&p.tinted_pipeline);
                    pass.set_bind_group(1, &p.cloth_material, &[]);
                    pass.set_vertex_buffer(0, m.vertices.slice(..));
                    pass.set_vertex_buffer(1, tints.slice(..));
                    pass.set_index_buffer(m.indices.slice(..), wgpu::IndexFormat::Uint32);
                    pass.draw_indexed(0..m.index_count, 0, 0..1);
                }
            }
        }
        // the coarsest avatar level whose cells stay small on screen, judged at the point of
        // the avatar's box nearest the eye
        let level = self.lod_max_cell_px.map_or(0, |max_px| {
            let near = eye.clamp(self.avatar_bounds.min, self.avatar_bounds.max);
            let dist = (near - eye).length().max(1e-3);
            let px_per_m = h / (2.0 * dist * (0.5 * camera.fov_y).tan());
            let cells: Vec<f32> = self.avatar.iter().map(|(c, _)| *c).collect();
            super::lod::pick(&cells, px_per_m, max_px)
        });
        self.avatar_drawn_triangles = 0;
        if options.avatar {
            if let Some((_, m)) = self.avatar.get(level) {
                self.avatar_drawn_triangles = m.index_count / 3;
                let pipeline = if self.avatar_closed {
                    &p.avatar_pipeline
                } else {
                    &p.cloth_pipeline
                };
                draw_mesh(&mut pass, m, pipeline, &p.avatar_material);
            }
        }
        if options.particles {
            if let Some((buf, count, _)) = &self.points {
                if *count > 0 {
                    pass.set_pipeline(&p.points_pipeline);
                    pass.set_vertex_buffer(0, buf.slice(..));
                    pass.draw(0..6, 0..*count);
                }
            }
        }
        let mut lines = Vec::new();
        if options.grid {
            lines.extend(self.grid.as_ref());
        }
        if options.wireframe {
            lines.extend(self.wire.as_ref());
        }
        for l in lines {
            if l.count > 0 {
                pass.set_pipeline(&p.lines_pipeline);
                pass.set_vertex_buffer(0, l.vertices.slice(..));
                pass.draw(0..l.count, 0..1);
            }
        }
    }
}

fn upload_mesh(
    gpu: &Gpu,
    label: &str,
    vertices: &[MeshVertex],
    indices: &[u32],
) -> Option<GpuMesh> {
    if vertices.is_empty() || indices.is_empty() {
        return None;
    }
    let usage = wgpu::BufferUsages::COPY_DST;
    let vertices_buf = gpu
        .device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(&format!("{label} vertices")),
            contents: bytemuck::cast_slice(vertices),
            usage: wgpu::BufferUsages::VERTEX | usage,
        });
    let indices_buf = gpu
        .device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(&format!("{label} indices")),
            contents: bytemuck::cast_slice(indices),
            usage: wgpu::BufferUsages::INDEX | usage,
        });
    Some(GpuMesh {
        vertices: vertices_buf,
        indices: indices_buf,
        index_count: indices.len() as u32,
        vertex_capacity: vertices.len(),
        index_capacity: indices.len(),
    })
}

fn write_lines(gpu: &Gpu, slot: &mut Option<GpuLines>, label: &str, lines: &[LineVertex]) {
    if lines.is_empty() {
        *slot = None;
        return;
    }
    match slot {
        Some(l) if l.capacity >= lines.len() => {
            gpu.queue
                .write_buffer(&l.vertices, 0, bytemuck::cast_slice(lines));
            l.count = lines.len() as u32;
        }
        _ => {
            let vertices = gpu
                .device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(label),
                    contents: bytemuck::cast_slice(lines),
                    usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                });
            *slot = Some(GpuLines {
                vertices,
                count: lines.len() as u32,
                capacity: lines.len(),
            });
        }
    }
}

/// A 4 m × 4 m grid at height `y` centred under `center`: 10 cm lines, brighter every 50 cm,
/// fading out towards the edge.
fn grid_lines(gpu: &Gpu, y: f32, center: Vec3) -> GpuLines {
    let half = 20i32;
    let step = 0.1f32;
    let (cx, cz) = (
        (center.x / 0.5).round() * 0.5,
        (center.z / 0.5).round() * 0.5,
    );
    let mut v = Vec::new();
    for i in -half..=half {
        let major = i % 5 == 0;
        let fade = 1.0 - (i.abs() as f32 / half as f32).powi(2);
        let a = if major { 0.32 } else { 0.13 } * fade;
        let color = [0.75, 0.78, 0.82, a];
        let o = i as f32 * step;
        let e = half as f32 * step;
        for (p, q) in [
            (Vec3::new(cx + o, y, cz - e), Vec3::new(cx + o, y, cz + e)),
            (Vec3::new(cx - e, y, cz + o), Vec3::new(cx + e, y, cz + o)),
        ] {
            v.push(LineVertex {
                position: p.to_array(),
                color,
            });
            v.push(LineVertex {
                position: q.to_array(),
                color,
            });
        }
    }
    let vertices = gpu
        .device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("ground grid"),
            contents: bytemuck::cast_slice(&v),
            usage: wgpu::BufferUsages::VERTEX,
        });
    GpuLines {
        vertices,
        count: v.len() as u32,
        capacity: v.len(),
    }
}

/// The core's area-weighted vertex normals (one rule for renderer, export and cloth).
pub use crate::mesh::vertex_normals;

/// True when `mesh` is a closed 2-manifold (welded by position) wound counter-clockwise seen
/// from outside: every welded edge is used once in each direction and the enclosed volume is
/// positive. Only then may its back faces be culled without opening holes.
fn closed_and_outward(mesh: &TriMesh) -> bool {
    if !crate::mesh::topology::facts(mesh).is_closed_manifold() {
        return false;
    }
    let weld = mesh.weld_map();
    let mut directed = std::collections::HashSet::with_capacity(mesh.triangles.len() * 3);
    let mut volume6 = 0.0f64;
    for t in &mesh.triangles {
        let Some(w) = t
            .iter()
            .map(|&i| weld.get(i as usize).copied())
            .collect::<Option<Vec<u32>>>()
        else {
            return false;
        };
        if w[0] == w[1] || w[1] == w[2] || w[0] == w[2] {
            continue;
        }
        for k in 0..3 {
            if !directed.insert((w[k], w[(k + 1) % 3])) {
                return false;
            }
        }
        let [a, b, c] = t.map(|i| mesh.positions[i as usize].as_dvec3());
        volume6 += a.dot(b.cross(c));
    }
    volume6 > 0.0
}

/// Each undirected edge of `triangles` once, sorted.
fn unique_edges(triangles: &[[u32; 3]]) -> Vec<(u32, u32)> {
    let mut e: Vec<(u32, u32)> = triangles
        .iter()
        .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
        .map(|(a, b)| (a.min(b), a.max(b)))
        .collect();
    e.sort_unstable();
    e.dedup();
    e
}

/// Renders `scene` offscreen at `width × height` (4× MSAA where supported) into an sRGB image.
pub fn render_offscreen(
    gpu: &Gpu,
    scene: &Scene<'_>,
    camera: &OrbitCamera,
    width: u32,
    height: u32,
) -> Result<image::RgbaImage, GpuError> {
    let max = gpu.max_texture_side();
    if width == 0 || height == 0 || width > max || height > max {
        return Err(GpuError::Runtime {
            what: "offscreen render",
            message: format!("image size {width}x{height} must be within 1..={max}"),
        });
    }
    let samples = supported_samples(gpu, OFFSCREEN_FORMAT, 4);
    let mut renderer = SceneRenderer::new(gpu, OFFSCREEN_FORMAT, samples)?;
    // pictures are for keeping: the full avatar mesh, whatever the zoom
    renderer.set_lod(None);
    let (texture, targets) = gpu.scoped("offscreen render", || {
        renderer.set_avatar(gpu, scene.avatar);
        renderer.set_cloth(gpu, scene.cloth);
        let texture = gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("offscreen colour"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: OFFSCREEN_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let targets = RenderTargets::new(gpu, OFFSCREEN_FORMAT, samples, width, height);
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("offscreen encoder"),
            });
        renderer.render(
            gpu,
            &mut encoder,
            &view,
            &targets,
            camera,
            &scene.options,
            None,
        );
        gpu.queue.submit([encoder.finish()]);
        (texture, targets)
    })?;
    let bytes = read_texture(gpu, &texture, 4)?;
    drop(targets);
    image::RgbaImage::from_raw(width, height, bytes)
        .ok_or_else(|| GpuError::Readback("readback size does not match the image".into()))
}

/// Offscreen entry for `tryon drape --screenshot OUT.png`: a headless device, the camera framed
/// on the scene from the front-right, a `width × height` render written as PNG to `out`.
pub fn screenshot_scene(
    scene: &Scene<'_>,
    width: u32,
    height: u32,
    out: &std::path::Path,
) -> Result<(), GpuError> {
    let gpu = Gpu::new_headless()?;
    let mut camera = OrbitCamera::default();
    camera.frame(&scene_bounds(scene), width as f32 / height.max(1) as f32);
    let img = render_offscreen(&gpu, scene, &camera, width, height)?;
    img.save(out).map_err(|e| GpuError::Runtime {
        what: "writing the screenshot",
        message: format!("{}: {e}", out.display()),
    })
}
