//! GPU baker: renders the front and back body maps of §2.2–2.3 with wgpu and reads them back
//! into the same [`BodyMaps`] the CPU reference baker produces.
//!
//! Each camera is one offscreen pass with no culling over the ε-offset body (the offset is done
//! in the vertex shader). Linear depth goes to an R32Float colour target (with a Depth32Float
//! buffer for the nearest-surface test) and world normals to an Rgba16Float target; both are
//! read back with `copy_texture_to_buffer`, which every backend supports for colour formats
//! (depth-texture copies are not portable, see the stack notes). Rows are flipped on readback:
//! the framebuffer's row 0 is the top, a map's row 0 is the bottom.

use super::gpu_data::{BakeUniforms, BakeVertex};
use super::{read_texture, Gpu, GpuError};
use crate::bake::layers::{layered_from_crossings, Crossing, Crossings};
use crate::bake::{body_frame, BakeError, LayeredMaps};
use crate::collide::frame::Side;
use crate::collide::maps::{encode_normal, BodyMaps, SideMaps, FAR};
use crate::mesh::TriMesh;
use crate::params::MAP_SIZE_RANGE;
use glam::Vec3;
use wgpu::util::DeviceExt;

const NORMAL_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
const LINEAR_DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// Why a GPU bake failed.
#[derive(Debug, thiserror::Error)]
pub enum GpuBakeError {
    /// Invalid input (the same checks as the CPU baker).
    #[error(transparent)]
    Input(#[from] BakeError),
    /// The map does not fit the device's textures.
    #[error("map size {size} exceeds this GPU's largest texture ({max} pixels); use a smaller map or the CPU baker")]
    TooLarge {
        /// Requested map side.
        size: u32,
        /// The device's `max_texture_dimension_2d`.
        max: u32,
    },
    /// The GPU failed.
    #[error(transparent)]
    Gpu(#[from] GpuError),
}

/// The bake pipeline, built once and reused for every bake.
#[derive(Debug)]
pub struct GpuBaker {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    /// Depth peeling (the layered maps): the same vertex stage, `fs_peel`.
    peel_pipeline: wgpu::RenderPipeline,
    peel_layout: wgpu::BindGroupLayout,
}

/// Most depth-peeling passes of one layered bake (a ray through a whole body crosses it at
/// most a few dozen times; the peeling also stops at the first pass that keeps nothing).
pub const MAX_PEELS: u32 = 64;

impl GpuBaker {
    /// Compiles shaders/bake.wgsl and builds the two pipelines (the nearest surface, and the
    /// depth peeling of the layered maps).
    pub fn new(gpu: &Gpu) -> Result<GpuBaker, GpuError> {
        gpu.scoped("bake pipeline creation", || {
            let device = &gpu.device;
            let module = super::shaders::BAKE.module(device);
            let uniform = wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            };
            let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("bake bind group layout"),
                entries: &[uniform],
            });
            let peel_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("peel bind group layout"),
                entries: &[
                    uniform,
                    wgpu::BindGroupLayoutEntry {
                        binding: 1,
                        visibility: wgpu::ShaderStages::FRAGMENT,
                        ty: wgpu::BindingType::Texture {
                            sample_type: wgpu::TextureSampleType::Float { filterable: false },
                            view_dimension: wgpu::TextureViewDimension::D2,
                            multisampled: false,
                        },
                        count: None,
                    },
                ],
            });
            let make = |layout: &wgpu::BindGroupLayout, fragment: &str, label: &str| {
                let pipeline_layout =
                    device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                        label: Some(label),
                        bind_group_layouts: &[Some(layout)],
                        immediate_size: 0,
                    });
                let attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3];
                device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                    label: Some(label),
                    layout: Some(&pipeline_layout),
                    vertex: wgpu::VertexState {
                        module: &module,
                        entry_point: Some("vs_main"),
                        compilation_options: Default::default(),
                        buffers: &[Some(wgpu::VertexBufferLayout {
                            array_stride: std::mem::size_of::<BakeVertex>() as u64,
                            step_mode: wgpu::VertexStepMode::Vertex,
                            attributes: &attributes,
                        })],
                    },
                    primitive: wgpu::PrimitiveState {
                        topology: wgpu::PrimitiveTopology::TriangleList,
                        cull_mode: None,
                        ..Default::default()
                    },
                    depth_stencil: Some(wgpu::DepthStencilState {
                        format: DEPTH_FORMAT,
                        depth_write_enabled: Some(true),
                        depth_compare: Some(wgpu::CompareFunction::Less),
                        stencil: Default::default(),
                        bias: Default::default(),
                    }),
                    multisample: Default::default(),
                    fragment: Some(wgpu::FragmentState {
                        module: &module,
                        entry_point: Some(fragment),
                        compilation_options: Default::default(),
                        targets: &[
                            Some(wgpu::ColorTargetState {
                                format: NORMAL_FORMAT,
                                blend: None,
                                write_mask: wgpu::ColorWrites::ALL,
                            }),
                            Some(wgpu::ColorTargetState {
                                format: LINEAR_DEPTH_FORMAT,
                                blend: None,
                                write_mask: wgpu::ColorWrites::ALL,
                            }),
                        ],
                    }),
                    multiview_mask: None,
                    cache: None,
                })
            };
            GpuBaker {
                pipeline: make(&layout, "fs_main", "bake pipeline"),
                peel_pipeline: make(&peel_layout, "fs_peel", "peel pipeline"),
                layout,
                peel_layout,
            }
        })
    }

    /// Bakes `body` offset by `epsilon_m` metres into `map_size`² front and back maps.
    pub fn bake(
        &self,
        gpu: &Gpu,
        body: &TriMesh,
        epsilon_m: f32,
        map_size: u32,
    ) -> Result<BodyMaps, GpuBakeError> {
        if map_size < MAP_SIZE_RANGE.0 || map_size > MAP_SIZE_RANGE.1 {
            return Err(BakeError::MapSize(map_size).into());
        }
        let max = gpu.max_texture_side();
        if map_size > max {
            return Err(GpuBakeError::TooLarge {
                size: map_size,
                max,
            });
        }
        if !epsilon_m.is_finite() || epsilon_m < 0.0 {
            return Err(BakeError::Epsilon(epsilon_m).into());
        }
        let n_vert = body.positions.len();
        if body.triangles.is_empty()
            || body.normals.len() != n_vert
            || body.positions.iter().any(|p| !p.is_finite())
            || body
                .triangles
                .iter()
                .any(|t| t.iter().any(|&i| i as usize >= n_vert))
        {
            return Err(BakeError::BadMesh.into());
        }
        let frame = body_frame(body, epsilon_m);
        let mut maps = BodyMaps::empty(frame, map_size, epsilon_m);
        let up = self.upload(gpu, body, map_size, false)?;
        for side in [Side::Front, Side::Back] {
            let bind = self.bind(gpu, &frame, epsilon_m, side, None)?;
            self.draw_into(gpu, &self.pipeline, &bind, &up, 1)?;
            let normals = read_texture(gpu, &up.targets[0], 8)?;
            let depth = read_texture(gpu, &up.targets[1], 4)?;
            fill_side(maps.side_mut(side), map_size, &normals, &depth);
        }
        Ok(maps)
    }

    /// The layered maps of `body` (offset `epsilon_m`), built on its two-map bake `two` (from
    /// [`GpuBaker::bake`], same body and offset): every crossing of each front ray is found by
    /// depth peeling (at most [`MAX_PEELS`] passes, until one keeps nothing), then
    /// `bake::layers::layered_from_crossings` deals the inside intervals to slabs, the same
    /// code as the CPU bake's.
    pub fn bake_layered_on(
        &self,
        gpu: &Gpu,
        body: &TriMesh,
        two: BodyMaps,
    ) -> Result<LayeredMaps, GpuBakeError> {
        let (frame, map_size, epsilon_m) = (two.frame, two.size, two.epsilon_m);
        let n = map_size as usize;
        let up = self.upload(gpu, body, map_size, true)?;
        // per peel, per framebuffer pixel: the crossing kept, if any
        let mut layers: Vec<Vec<Option<Crossing>>> = Vec::new();
        for k in 0..MAX_PEELS as usize {
            // ping-pong: this pass writes linear depth to one target and reads the other
            let (write, read) = if k % 2 == 0 { (1, 3) } else { (3, 1) };
            if k == 0 {
                clear_depth(gpu, &up.targets[read], -1.0)?;
            }
            let read_view = up.targets[read].create_view(&Default::default());
            let bind = self.bind(gpu, &frame, epsilon_m, Side::Front, Some(&read_view))?;
            self.draw_into(gpu, &self.peel_pipeline, &bind, &up, write)?;
            let normals = read_texture(gpu, &up.targets[0], 8)?;
            let depth = read_texture(gpu, &up.targets[write], 4)?;
            let layer = peeled(n, &normals, &depth);
            if layer.iter().all(Option::is_none) {
                break;
            }
            layers.push(layer);
        }
        // compressed rows in map order (row 0 at the bottom), each pixel's crossings nearest first
        let mut start = Vec::with_capacity(n * n + 1);
        start.push(0u32);
        let mut list = Vec::new();
        for map_i in 0..n * n {
            let (x, y) = (map_i % n, map_i / n);
            let fb = (n - 1 - y) * n + x;
            list.extend(layers.iter().filter_map(|l| l[fb]));
            start.push(list.len() as u32);
        }
        Ok(layered_from_crossings(two, Crossings { start, list }))
    }

    /// The maps the collision reads (`bake::bake_for_collision`, on the GPU): the layered maps
    /// of `body` on its two-map bake `two`, and the side view where the front/back view misses
    /// the inside (its turned body's layered maps peeled here too).
    pub fn bake_for_collision_on(
        &self,
        gpu: &Gpu,
        body: &TriMesh,
        two: BodyMaps,
    ) -> Result<LayeredMaps, GpuBakeError> {
        let (eps, size) = (two.epsilon_m, two.size);
        let mut l = self.bake_layered_on(gpu, body, two)?;
        l.add_side_view_with(body, |turned| {
            let two = self.bake(gpu, turned, eps, size)?;
            self.bake_layered_on(gpu, turned, two)
        })?;
        Ok(l)
    }

    /// Uploads `body`'s vertices and indices and makes the targets of `map_size`² passes
    /// (normal, linear depth, depth buffer, and with `peel` a second linear depth target; the
    /// linear depth targets can then be sampled).
    fn upload(
        &self,
        gpu: &Gpu,
        body: &TriMesh,
        map_size: u32,
        peel: bool,
    ) -> Result<Upload, GpuError> {
        let device = &gpu.device;
        let vertices: Vec<BakeVertex> = body
            .positions
            .iter()
            .zip(&body.normals)
            .map(|(p, n)| BakeVertex {
                position: p.to_array(),
                normal: n.to_array(),
            })
            .collect();
        let indices: Vec<u32> = body.triangles.iter().flatten().copied().collect();
        gpu.scoped("bake upload", || {
            let vbuf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("bake vertices"),
                contents: bytemuck::cast_slice(&vertices),
                usage: wgpu::BufferUsages::VERTEX,
            });
            let ibuf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("bake indices"),
                contents: bytemuck::cast_slice(&indices),
                usage: wgpu::BufferUsages::INDEX,
            });
            let size = wgpu::Extent3d {
                width: map_size,
                height: map_size,
                depth_or_array_layers: 1,
            };
            let make = |label, format, usage| {
                device.create_texture(&wgpu::TextureDescriptor {
                    label: Some(label),
                    size,
                    mip_level_count: 1,
                    sample_count: 1,
                    dimension: wgpu::TextureDimension::D2,
                    format,
                    usage,
                    view_formats: &[],
                })
            };
            let color = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC;
            let depth = if peel {
                color | wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST
            } else {
                color
            };
            let mut targets = vec![
                make("bake normal target", NORMAL_FORMAT, color),
                make("bake linear depth target", LINEAR_DEPTH_FORMAT, depth),
                make(
                    "bake depth buffer",
                    DEPTH_FORMAT,
                    wgpu::TextureUsages::RENDER_ATTACHMENT,
                ),
            ];
            if peel {
                targets.push(make("peel linear depth target", LINEAR_DEPTH_FORMAT, depth));
            }
            Upload {
                vbuf,
                ibuf,
                count: indices.len() as u32,
                targets,
            }
        })
    }

    /// The bind group of one pass: the camera of `side` in `frame`, and for a peeling pass the
    /// previous pass's linear depth.
    fn bind(
        &self,
        gpu: &Gpu,
        frame: &crate::collide::frame::BodyFrame,
        epsilon_m: f32,
        side: Side,
        prev: Option<&wgpu::TextureView>,
    ) -> Result<wgpu::BindGroup, GpuError> {
        let uniforms = BakeUniforms {
            center: frame.center.extend(0.0).to_array(),
            params: [
                frame.phi,
                frame.size.z,
                epsilon_m,
                if side == Side::Front { 1.0 } else { -1.0 },
            ],
        };
        gpu.scoped("bake bind group", || {
            let device = &gpu.device;
            let ubuf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("bake uniforms"),
                contents: bytemuck::bytes_of(&uniforms),
                usage: wgpu::BufferUsages::UNIFORM,
            });
            let mut entries = vec![wgpu::BindGroupEntry {
                binding: 0,
                resource: ubuf.as_entire_binding(),
            }];
            if let Some(v) = prev {
                entries.push(wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(v),
                });
            }
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("bake bind group"),
                layout: if prev.is_some() {
                    &self.peel_layout
                } else {
                    &self.layout
                },
                entries: &entries,
            })
        })
    }

    /// One pass of `pipeline` over the uploaded body into the normal target and the linear
    /// depth target `depth_target` (1, or 3 for the peeling's second).
    fn draw_into(
        &self,
        gpu: &Gpu,
        pipeline: &wgpu::RenderPipeline,
        bind: &wgpu::BindGroup,
        up: &Upload,
        depth_target: usize,
    ) -> Result<(), GpuError> {
        let views: Vec<wgpu::TextureView> = up
            .targets
            .iter()
            .map(|t| t.create_view(&wgpu::TextureViewDescriptor::default()))
            .collect();
        gpu.scoped("bake pass", || {
            let mut encoder = gpu
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("bake encoder"),
                });
            {
                let clear = |c: wgpu::Color| wgpu::Operations {
                    load: wgpu::LoadOp::Clear(c),
                    store: wgpu::StoreOp::Store,
                };
                let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("bake pass"),
                    color_attachments: &[
                        Some(wgpu::RenderPassColorAttachment {
                            view: &views[0],
                            depth_slice: None,
                            resolve_target: None,
                            ops: clear(wgpu::Color::TRANSPARENT),
                        }),
                        Some(wgpu::RenderPassColorAttachment {
                            view: &views[depth_target],
                            depth_slice: None,
                            resolve_target: None,
                            ops: clear(wgpu::Color {
                                r: FAR as f64,
                                g: 0.0,
                                b: 0.0,
                                a: 1.0,
                            }),
                        }),
                    ],
                    depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                        view: &views[2],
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
                pass.set_pipeline(pipeline);
                pass.set_bind_group(0, bind, &[]);
                pass.set_vertex_buffer(0, up.vbuf.slice(..));
                pass.set_index_buffer(up.ibuf.slice(..), wgpu::IndexFormat::Uint32);
                pass.draw_indexed(0..up.count, 0, 0..1);
            }
            gpu.queue.submit([encoder.finish()]);
        })
    }
}

/// The uploaded body and the pass targets (normal, linear depth, depth buffer[, peel depth]).
struct Upload {
    vbuf: wgpu::Buffer,
    ibuf: wgpu::Buffer,
    count: u32,
    targets: Vec<wgpu::Texture>,
}

/// Fills an R32Float texture with `value` (the first peeling pass reads it as "nothing kept
/// yet").
fn clear_depth(gpu: &Gpu, t: &wgpu::Texture, value: f32) -> Result<(), GpuError> {
    let (w, h) = (t.width(), t.height());
    let data: Vec<u8> = std::iter::repeat_n(value.to_le_bytes(), (w * h) as usize)
        .flatten()
        .collect();
    gpu.scoped("peel clear", || {
        gpu.queue.write_texture(
            t.as_image_copy(),
            &data,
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
    })
}

/// One peeled layer's readbacks as a crossing per framebuffer pixel (None where nothing was
/// kept).
fn peeled(n: usize, normals_f16: &[u8], depth_f32: &[u8]) -> Vec<Option<Crossing>> {
    use rayon::prelude::*;
    (0..n * n)
        .into_par_iter()
        .map(|src| {
            let d4 = &depth_f32[src * 4..src * 4 + 4];
            let z = f32::from_le_bytes([d4[0], d4[1], d4[2], d4[3]]);
            (z < FAR).then(|| {
                let c = &normals_f16[src * 8..src * 8 + 8];
                let h = |k: usize| f16_to_f32(u16::from_le_bytes([c[2 * k], c[2 * k + 1]]));
                Crossing {
                    z,
                    facing: if h(3) >= 0.0 { 1 } else { -1 },
                    normal: encode_normal(Vec3::new(h(0), h(1), h(2))),
                }
            })
        })
        .collect()
}

/// Converts framebuffer-order readbacks (row 0 on top) into a map side (row 0 at the bottom).
fn fill_side(out: &mut SideMaps, size: u32, normals_f16: &[u8], depth_f32: &[u8]) {
    use rayon::prelude::*;
    let n = size as usize;
    out.depth
        .par_chunks_mut(n)
        .zip(out.normal.par_chunks_mut(n))
        .enumerate()
        .for_each(|(map_row, (depth_row, normal_row))| {
            let fb_row = n - 1 - map_row;
            for x in 0..n {
                let src = fb_row * n + x;
                let d4 = &depth_f32[src * 4..src * 4 + 4];
                let z = f32::from_le_bytes([d4[0], d4[1], d4[2], d4[3]]);
                if z < FAR {
                    let c = &normals_f16[src * 8..src * 8 + 8];
                    let h = |k: usize| f16_to_f32(u16::from_le_bytes([c[2 * k], c[2 * k + 1]]));
                    depth_row[x] = z;
                    normal_row[x] = encode_normal(Vec3::new(h(0), h(1), h(2)));
                } else {
                    depth_row[x] = FAR;
                    normal_row[x] = [0, 0];
                }
            }
        });
}

/// IEEE half to single precision (no `half` crate needed for one readback).
fn f16_to_f32(h: u16) -> f32 {
    let sign = ((h >> 15) as u32) << 31;
    let exp = ((h >> 10) & 0x1f) as u32;
    let mant = (h & 0x3ff) as u32;
    let bits = match (exp, mant) {
        (0, 0) => sign,
        (0, m) => {
            // subnormal: value = m * 2^-24
            let v = m as f32 * (1.0 / 16_777_216.0);
            return if sign != 0 { -v } else { v };
        }
        (0x1f, m) => sign | 0x7f80_0000 | (m << 13),
        (e, m) => sign | ((e + 112) << 23) | (m << 13),
    };
    f32::from_bits(bits)
}

/// One-shot GPU bake (builds the pipeline, then [`GpuBaker::bake`]).
pub fn bake_gpu(
    gpu: &Gpu,
    body: &TriMesh,
    epsilon_m: f32,
    map_size: u32,
) -> Result<BodyMaps, GpuBakeError> {
    GpuBaker::new(gpu)?.bake(gpu, body, epsilon_m, map_size)
}

#[cfg(test)]
mod tests {
    use super::f16_to_f32;

    #[test]
    fn half_floats_decode() {
        assert_eq!(f16_to_f32(0x3c00), 1.0);
        assert_eq!(f16_to_f32(0xbc00), -1.0);
        assert_eq!(f16_to_f32(0x3800), 0.5);
        assert_eq!(f16_to_f32(0x0000), 0.0);
        assert!((f16_to_f32(0x0001) - 5.96e-8).abs() < 1e-9);
    }
}
