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
use crate::bake::{body_frame, BakeError};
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
}

impl GpuBaker {
    /// Compiles shaders/bake.wgsl and builds the pipeline.
    pub fn new(gpu: &Gpu) -> Result<GpuBaker, GpuError> {
        gpu.scoped("bake pipeline creation", || {
            let device = &gpu.device;
            let module = super::shaders::BAKE.module(device);
            let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("bake bind group layout"),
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
            let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("bake pipeline layout"),
                bind_group_layouts: &[Some(&layout)],
                immediate_size: 0,
            });
            let attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3];
            let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("bake pipeline"),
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
                    entry_point: Some("fs_main"),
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
            });
            GpuBaker { pipeline, layout }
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
        let (vbuf, ibuf, targets) = gpu.scoped("bake upload", || {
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
            let targets = [
                make("bake normal target", NORMAL_FORMAT, color),
                make("bake linear depth target", LINEAR_DEPTH_FORMAT, color),
                make(
                    "bake depth buffer",
                    DEPTH_FORMAT,
                    wgpu::TextureUsages::RENDER_ATTACHMENT,
                ),
            ];
            (vbuf, ibuf, targets)
        })?;
        let views = targets
            .each_ref()
            .map(|t| t.create_view(&wgpu::TextureViewDescriptor::default()));

        for side in [Side::Front, Side::Back] {
            let uniforms = BakeUniforms {
                center: frame.center.extend(0.0).to_array(),
                params: [
                    frame.phi,
                    frame.size.z,
                    epsilon_m,
                    if side == Side::Front { 1.0 } else { -1.0 },
                ],
            };
            gpu.scoped("bake pass", || {
                let ubuf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("bake uniforms"),
                    contents: bytemuck::bytes_of(&uniforms),
                    usage: wgpu::BufferUsages::UNIFORM,
                });
                let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("bake bind group"),
                    layout: &self.layout,
                    entries: &[wgpu::BindGroupEntry {
                        binding: 0,
                        resource: ubuf.as_entire_binding(),
                    }],
                });
                let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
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
                                view: &views[1],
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
                    pass.set_pipeline(&self.pipeline);
                    pass.set_bind_group(0, &bind, &[]);
                    pass.set_vertex_buffer(0, vbuf.slice(..));
                    pass.set_index_buffer(ibuf.slice(..), wgpu::IndexFormat::Uint32);
                    pass.draw_indexed(0..indices.len() as u32, 0, 0..1);
                }
                gpu.queue.submit([encoder.finish()]);
            })?;
            let normals = read_texture(gpu, &targets[0], 8)?;
            let depth = read_texture(gpu, &targets[1], 4)?;
            fill_side(maps.side_mut(side), map_size, &normals, &depth);
        }
        Ok(maps)
    }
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
