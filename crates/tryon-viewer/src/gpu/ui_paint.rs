//! Draws egui's output (its tessellated triangles and textures) with wgpu, in place of
//! egui-wgpu's renderer, whose fragment shader costs a software rasteriser about ten times
//! more than it must.
//!
//! Lavapipe (Mesa's software Vulkan) runs every instruction of a fragment shader on every
//! fragment, both sides of each branch included, so egui-wgpu's shader pays for its dithering
//! and its "predictable filtering" path (four texel loads with integer modulo) even when both are
//! switched off: measured, 155 ms of rasteriser CPU for the viewer's panels at 1280 × 720. This
//! painter draws the same triangles with the same blending through `shaders/ui.wgsl`
//! (texture × colour, nothing else). Paint callbacks are not supported (the viewer uses none).

use super::gpu_data::UiUniforms;
use super::Gpu;
use egui::epaint::{self, ImageDelta, Primitive, TextureId};
use std::collections::HashMap;

/// Size of the target in physical pixels and egui's scale.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Screen {
    /// Target width, height in pixels.
    pub size_px: [u32; 2],
    /// Physical pixels per egui point.
    pub pixels_per_point: f32,
}

impl Screen {
    fn size_points(&self) -> [f32; 2] {
        let ppp = self.pixels_per_point.max(1e-6);
        [self.size_px[0] as f32 / ppp, self.size_px[1] as f32 / ppp]
    }

    /// The scissor rectangle (x, y, width, height in pixels) of an egui clip rect, clamped to
    /// the target: egui-wgpu's rounding, so clipping is pixel-identical.
    pub fn scissor(&self, clip: &egui::Rect) -> [u32; 4] {
        let ppp = self.pixels_per_point;
        let [w, h] = self.size_px;
        let round = |v: f32| (v * ppp).round().max(0.0) as u32;
        let x0 = round(clip.min.x).min(w);
        let y0 = round(clip.min.y).min(h);
        let x1 = round(clip.max.x).clamp(x0, w);
        let y1 = round(clip.max.y).clamp(y0, h);
        [x0, y0, x1 - x0, y1 - y0]
    }
}

/// One texture egui can draw: its bind group and, for egui-managed textures, the texture and
/// options (so partial updates can write into it).
#[derive(Debug)]
struct UiTexture {
    texture: Option<wgpu::Texture>,
    options: Option<epaint::textures::TextureOptions>,
    bind_group: wgpu::BindGroup,
}

/// One draw of [`UiPainter::render`]: scissor and index range of one clipped mesh.
#[derive(Debug, Clone)]
struct Job {
    scissor: [u32; 4],
    texture: TextureId,
    indices: std::ops::Range<u32>,
    base_vertex: i32,
}

/// egui's painter for wgpu: pipeline, textures, and this frame's vertex and index buffers.
#[derive(Debug)]
pub struct UiPainter {
    pipeline: wgpu::RenderPipeline,
    uniform_buffer: wgpu::Buffer,
    uniform_group: wgpu::BindGroup,
    uniforms: Option<UiUniforms>,
    texture_layout: wgpu::BindGroupLayout,
    samplers: HashMap<epaint::textures::TextureOptions, wgpu::Sampler>,
    textures: HashMap<TextureId, UiTexture>,
    next_user_id: u64,
    vertex_buffer: Option<wgpu::Buffer>,
    index_buffer: Option<wgpu::Buffer>,
    /// This frame's vertices and indices, gathered before one upload each.
    vertices: Vec<epaint::Vertex>,
    indices: Vec<u32>,
    jobs: Vec<Job>,
}

impl UiPainter {
    /// A painter drawing into targets of `format` (gamma-encoded formats are what egui
    /// expects; an sRGB format gets a shader that decodes first).
    pub fn new(gpu: &Gpu, format: wgpu::TextureFormat) -> UiPainter {
        let device = &gpu.device;
        let uniform_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("ui uniforms layout"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let texture_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("ui texture layout"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("ui pipeline layout"),
            bind_group_layouts: &[Some(&uniform_layout), Some(&texture_layout)],
            immediate_size: 0,
        });
        let module = super::shaders::UI.module(device);
        let attributes = wgpu::vertex_attr_array![0 => Float32x2, 1 => Float32x2, 2 => Unorm8x4];
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("ui pipeline"),
            layout: Some(&layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<epaint::Vertex>() as u64,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &attributes,
                })],
            },
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::TriangleList,
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: None,
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some(if format.is_srgb() {
                    "fs_main_srgb_target"
                } else {
                    "fs_main"
                }),
                compilation_options: Default::default(),
                // egui's colours are premultiplied; the same factors as egui-wgpu
                targets: &[Some(wgpu::ColorTargetState {
                    format,
                    blend: Some(wgpu::BlendState {
                        color: wgpu::BlendComponent {
                            src_factor: wgpu::BlendFactor::One,
                            dst_factor: wgpu::BlendFactor::OneMinusSrcAlpha,
                            operation: wgpu::BlendOperation::Add,
                        },
                        alpha: wgpu::BlendComponent {
                            src_factor: wgpu::BlendFactor::OneMinusDstAlpha,
                            dst_factor: wgpu::BlendFactor::One,
                            operation: wgpu::BlendOperation::Add,
                        },
                    }),
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        let uniform_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("ui uniforms"),
            size: std::mem::size_of::<UiUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let uniform_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("ui uniforms"),
            layout: &uniform_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: uniform_buffer.as_entire_binding(),
            }],
        });
        UiPainter {
            pipeline,
            uniform_buffer,
            uniform_group,
            uniforms: None,
            texture_layout,
            samplers: HashMap::new(),
            textures: HashMap::new(),
            next_user_id: 0,
            vertex_buffer: None,
            index_buffer: None,
            vertices: Vec::new(),
            indices: Vec::new(),
            jobs: Vec::new(),
        }
    }

    fn sampler(&mut self, gpu: &Gpu, options: epaint::textures::TextureOptions) -> wgpu::Sampler {
        self.samplers
            .entry(options)
            .or_insert_with(|| {
                let filter = |f| match f {
                    epaint::textures::TextureFilter::Nearest => wgpu::FilterMode::Nearest,
                    epaint::textures::TextureFilter::Linear => wgpu::FilterMode::Linear,
                };
                let address = match options.wrap_mode {
                    epaint::textures::TextureWrapMode::ClampToEdge => {
                        wgpu::AddressMode::ClampToEdge
                    }
                    epaint::textures::TextureWrapMode::Repeat => wgpu::AddressMode::Repeat,
                    epaint::textures::TextureWrapMode::MirroredRepeat => {
                        wgpu::AddressMode::MirrorRepeat
                    }
                };
                gpu.device.create_sampler(&wgpu::SamplerDescriptor {
                    label: Some("ui sampler"),
                    mag_filter: filter(options.magnification),
                    min_filter: filter(options.minification),
                    address_mode_u: address,
                    address_mode_v: address,
                    ..Default::default()
                })
            })
            .clone()
    }

    fn bind_group(
        &self,
        gpu: &Gpu,
        view: &wgpu::TextureView,
        sampler: &wgpu::Sampler,
    ) -> wgpu::BindGroup {
        gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("ui texture"),
            layout: &self.texture_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(view),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Sampler(sampler),
                },
            ],
        })
    }

    /// Applies one of egui's texture changes (a new texture, or a patch of an existing one).
    /// A patch of a texture egui never created is ignored.
    pub fn update_texture(&mut self, gpu: &Gpu, id: TextureId, delta: &ImageDelta) {
        let epaint::ImageData::Color(image) = &delta.image;
        let [w, h] = image.size.map(|v| v as u32);
        if w == 0 || h == 0 || image.pixels.len() != (w * h) as usize {
            return;
        }
        let (texture, origin) = match delta.pos {
            Some(pos) => {
                let Some(t) = self.textures.get(&id).and_then(|t| t.texture.clone()) else {
                    return;
                };
                let origin = wgpu::Origin3d {
                    x: pos[0] as u32,
                    y: pos[1] as u32,
                    z: 0,
                };
                (t, origin)
            }
            None => {
                let t = gpu.device.create_texture(&wgpu::TextureDescriptor {
                    label: Some("ui texture"),
                    size: wgpu::Extent3d {
                        width: w,
                        height: h,
                        depth_or_array_layers: 1,
                    },
                    mip_level_count: 1,
                    sample_count: 1,
                    dimension: wgpu::TextureDimension::D2,
                    format: wgpu::TextureFormat::Rgba8Unorm,
                    usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
                    view_formats: &[],
                });
                (t, wgpu::Origin3d::ZERO)
            }
        };
        if origin.x + w > texture.width() || origin.y + h > texture.height() {
            return;
        }
        gpu.queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &texture,
                mip_level: 0,
                origin,
                aspect: wgpu::TextureAspect::All,
            },
            bytemuck::cast_slice(&image.pixels),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(4 * w),
                rows_per_image: Some(h),
            },
            wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
        );
        let same = self
            .textures
            .get(&id)
            .is_some_and(|t| delta.pos.is_some() && t.options == Some(delta.options));
        if !same {
            let sampler = self.sampler(gpu, delta.options);
            let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
            let bind_group = self.bind_group(gpu, &view, &sampler);
            self.textures.insert(
                id,
                UiTexture {
                    texture: Some(texture),
                    options: Some(delta.options),
                    bind_group,
                },
            );
        }
    }

    /// Applies a frame's texture changes: the new and patched ones, then those egui frees.
    pub fn update_textures(&mut self, gpu: &Gpu, delta: &mut epaint::textures::TexturesDelta) {
        for (id, deltas) in std::mem::take(&mut delta.set) {
            for d in &deltas {
                self.update_texture(gpu, id, d);
            }
        }
        for id in std::mem::take(&mut delta.free) {
            self.free_texture(&id);
        }
    }

    /// Forgets a texture (egui's own or one registered with [`Self::register_native_texture`]).
    pub fn free_texture(&mut self, id: &TextureId) {
        if let Some(UiTexture {
            texture: Some(t), ..
        }) = self.textures.remove(id)
        {
            t.destroy();
        }
    }

    /// Makes a wgpu texture view (gamma-encoded RGBA) drawable as an egui image; returns its id.
    pub fn register_native_texture(
        &mut self,
        gpu: &Gpu,
        view: &wgpu::TextureView,
        filter: wgpu::FilterMode,
    ) -> TextureId {
        let id = TextureId::User(self.next_user_id);
        self.next_user_id += 1;
        self.update_native_texture(gpu, view, filter, id);
        id
    }

    /// Points a registered id at another view (after a resize).
    pub fn update_native_texture(
        &mut self,
        gpu: &Gpu,
        view: &wgpu::TextureView,
        filter: wgpu::FilterMode,
        id: TextureId,
    ) {
        let f = match filter {
            wgpu::FilterMode::Nearest => epaint::textures::TextureFilter::Nearest,
            wgpu::FilterMode::Linear => epaint::textures::TextureFilter::Linear,
        };
        let options = epaint::textures::TextureOptions {
            magnification: f,
            minification: f,
            ..Default::default()
        };
        let sampler = self.sampler(gpu, options);
        let bind_group = self.bind_group(gpu, view, &sampler);
        self.textures.insert(
            id,
            UiTexture {
                texture: None,
                options: None,
                bind_group,
            },
        );
    }

    /// Uploads this frame's triangles (one vertex and one index buffer for all of them).
    pub fn prepare(&mut self, gpu: &Gpu, primitives: &[epaint::ClippedPrimitive], screen: &Screen) {
        let [w, h] = screen.size_points();
        let uniforms = UiUniforms {
            screen_size: [w, h, 0.0, 0.0],
        };
        if self.uniforms != Some(uniforms) {
            gpu.queue
                .write_buffer(&self.uniform_buffer, 0, bytemuck::bytes_of(&uniforms));
            self.uniforms = Some(uniforms);
        }
        self.vertices.clear();
        self.indices.clear();
        self.jobs.clear();
        for p in primitives {
            let Primitive::Mesh(mesh) = &p.primitive else {
                continue;
            };
            let scissor = screen.scissor(&p.clip_rect);
            if scissor[2] == 0 || scissor[3] == 0 || mesh.indices.is_empty() {
                continue;
            }
            let start = self.indices.len() as u32;
            self.jobs.push(Job {
                scissor,
                texture: mesh.texture_id,
                indices: start..start + mesh.indices.len() as u32,
                base_vertex: self.vertices.len() as i32,
            });
            self.vertices.extend_from_slice(&mesh.vertices);
            self.indices.extend_from_slice(&mesh.indices);
        }
        write_growing(
            gpu,
            &mut self.vertex_buffer,
            "ui vertices",
            wgpu::BufferUsages::VERTEX,
            bytemuck::cast_slice(&self.vertices),
        );
        write_growing(
            gpu,
            &mut self.index_buffer,
            "ui indices",
            wgpu::BufferUsages::INDEX,
            bytemuck::cast_slice(&self.indices),
        );
    }

    /// Triangles uploaded by the last [`Self::prepare`] (a software rasteriser's cost grows
    /// with them).
    pub fn triangles(&self) -> usize {
        self.indices.len() / 3
    }

    /// Records the triangles of the last [`Self::prepare`] into `pass` (whose target has the
    /// prepared screen's size). Meshes whose texture is unknown are skipped.
    pub fn render(&self, pass: &mut wgpu::RenderPass<'_>, screen: &Screen) {
        let (Some(vb), Some(ib)) = (&self.vertex_buffer, &self.index_buffer) else {
            return;
        };
        if self.jobs.is_empty() {
            return;
        }
        pass.set_viewport(
            0.0,
            0.0,
            screen.size_px[0] as f32,
            screen.size_px[1] as f32,
            0.0,
            1.0,
        );
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &self.uniform_group, &[]);
        pass.set_vertex_buffer(0, vb.slice(..));
        pass.set_index_buffer(ib.slice(..), wgpu::IndexFormat::Uint32);
        let mut bound: Option<TextureId> = None;
        for job in &self.jobs {
            let Some(t) = self.textures.get(&job.texture) else {
                continue;
            };
            if bound != Some(job.texture) {
                pass.set_bind_group(1, &t.bind_group, &[]);
                bound = Some(job.texture);
            }
            let [x, y, w, h] = job.scissor;
            pass.set_scissor_rect(x, y, w, h);
            pass.draw_indexed(job.indices.clone(), job.base_vertex, 0..1);
        }
        pass.set_scissor_rect(0, 0, screen.size_px[0], screen.size_px[1]);
    }
}

/// Writes `bytes` (a whole number of 4-byte words: egui's 20-byte vertices, `u32` indices) to
/// the buffer in `slot`, first replacing it by a larger one when it is too small.
fn write_growing(
    gpu: &Gpu,
    slot: &mut Option<wgpu::Buffer>,
    label: &str,
    usage: wgpu::BufferUsages,
    bytes: &[u8],
) {
    if bytes.is_empty() {
        return;
    }
    let need = bytes.len() as u64;
    if slot.as_ref().is_none_or(|b| b.size() < need) {
        *slot = Some(gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: need.max(64 * 1024).next_power_of_two(),
            usage: usage | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        }));
    }
    if let Some(b) = slot {
        gpu.queue.write_buffer(b, 0, bytes);
    }
}
