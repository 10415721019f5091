//! The wgpu device shared by the GPU baker, the scene renderer and the desktop app.
//!
//! Headless use (tests, `tryon drape --screenshot`) goes through [`Gpu::new_headless`]; the app
//! builds its instance with the window's display handle and passes its surface to
//! [`Gpu::from_instance`] so that the adapter can present to it. Backends follow `WGPU_BACKEND`
//! (`vulkan` on lavapipe is what CI uses, `gl` also works).

pub mod bake;
pub mod gpu_data;
pub mod lod;
pub mod render;
pub mod shaders;
pub mod ui_paint;

use std::sync::OnceLock;

/// Why a GPU could not be set up or used.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// No adapter: no GPU and no software rasteriser (lavapipe/llvmpipe) installed.
    #[error(
        "no GPU adapter found ({0}). Install a driver, or Mesa's software rasteriser: \
         `apt-get install libvulkan1 mesa-vulkan-drivers` (Vulkan) or \
         `libegl1 libegl-mesa0 libgl1-mesa-dri` (GL, with WGPU_BACKEND=gl)"
    )]
    NoAdapter(String),
    /// The adapter refused to create a device.
    #[error("could not create a GPU device: {0}")]
    Device(String),
    /// A validation or out-of-memory error while running GPU work.
    #[error("GPU error during {what}: {message}")]
    Runtime {
        /// What was being done.
        what: &'static str,
        /// The driver's or wgpu's message.
        message: String,
    },
    /// Mapping a readback buffer failed.
    #[error("GPU readback failed: {0}")]
    Readback(String),
}

/// Instance, adapter, device and queue.
#[derive(Debug)]
pub struct Gpu {
    /// The wgpu instance the adapter came from (the app creates its surface with it).
    pub instance: wgpu::Instance,
    /// The chosen adapter.
    pub adapter: wgpu::Adapter,
    /// The logical device.
    pub device: wgpu::Device,
    /// The device's queue.
    pub queue: wgpu::Queue,
    /// Scene pipelines compiled so far (one set per colour format and sample count), shared by
    /// every view that draws with them ([`render::ScenePipelines::shared`]).
    scene_pipelines: std::sync::Arc<std::sync::Mutex<Vec<std::sync::Arc<render::ScenePipelines>>>>,
}

impl Gpu {
    /// Another handle on the same instance, adapter, device, queue and pipeline cache (wgpu
    /// handles are shared), for a background job.
    pub fn share(&self) -> Gpu {
        Gpu {
            instance: self.instance.clone(),
            adapter: self.adapter.clone(),
            device: self.device.clone(),
            queue: self.queue.clone(),
            scene_pipelines: self.scene_pipelines.clone(),
        }
    }

    /// Device for offscreen work only (no window); backends from `WGPU_BACKEND`.
    pub fn new_headless() -> Result<Gpu, GpuError> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        Gpu::from_instance(instance, None)
    }

    /// Device from an existing instance, optionally required to present to `surface`.
    pub fn from_instance(
        instance: wgpu::Instance,
        surface: Option<&wgpu::Surface<'_>>,
    ) -> Result<Gpu, GpuError> {
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: surface,
            apply_limit_buckets: false,
        }))
        .map_err(|e| GpuError::NoAdapter(e.to_string()))?;
        // ask for everything the adapter offers: big maps need big textures and buffers
        let limits = adapter.limits();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("tryon device"),
            required_features: wgpu::Features::empty(),
            required_limits: limits,
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|e| GpuError::Device(e.to_string()))?;
        Ok(Gpu {
            instance,
            adapter,
            device,
            queue,
            scene_pipelines: Default::default(),
        })
    }

    /// One line naming the adapter and backend, e.g. "llvmpipe (LLVM 15.0.6, 256 bits) / Vulkan".
    pub fn describe(&self) -> String {
        let info = self.adapter.get_info();
        format!("{} / {:?}", info.name, info.backend)
    }

    /// True when the adapter is a software renderer on the CPU (lavapipe, llvmpipe, WARP):
    /// work the CPU code does as fast (the layered maps' depth peeling) is better done there.
    pub fn is_software(&self) -> bool {
        self.adapter.get_info().device_type == wgpu::DeviceType::Cpu
    }

    /// Largest texture side the device accepts.
    pub fn max_texture_side(&self) -> u32 {
        self.device.limits().max_texture_dimension_2d
    }

    /// Runs `f` inside a validation + out-of-memory error scope and reports the first error.
    pub fn scoped<T>(&self, what: &'static str, f: impl FnOnce() -> T) -> Result<T, GpuError> {
        let oom = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let val = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let out = f();
        let e1 = pollster::block_on(val.pop());
        let e2 = pollster::block_on(oom.pop());
        match e1.or(e2) {
            Some(e) => Err(GpuError::Runtime {
                what,
                message: e.to_string(),
            }),
            None => Ok(out),
        }
    }

    /// Blocks until all submitted work is done.
    pub fn wait(&self) -> Result<(), GpuError> {
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map(|_| ())
            .map_err(|e| GpuError::Runtime {
                what: "device poll",
                message: e.to_string(),
            })
    }
}

/// Row pitch in bytes of a `width`-texel readback with `bytes_per_texel`, padded to 256.
pub fn padded_bytes_per_row(width: u32, bytes_per_texel: u32) -> u32 {
    let unpadded = width * bytes_per_texel;
    let align = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    unpadded.div_ceil(align) * align
}

/// Copies a whole 2D texture into a mappable buffer, waits, and returns its rows **unpadded**
/// (framebuffer order: row 0 is the top).
pub fn read_texture(
    gpu: &Gpu,
    texture: &wgpu::Texture,
    bytes_per_texel: u32,
) -> Result<Vec<u8>, GpuError> {
    let (w, h) = (texture.width(), texture.height());
    let pitch = padded_bytes_per_row(w, bytes_per_texel);
    let buffer = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback buffer"),
        size: pitch as u64 * h as u64,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut encoder = gpu
        .device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("readback encoder"),
        });
    encoder.copy_texture_to_buffer(
        wgpu::TexelCopyTextureInfo {
            texture,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(pitch),
                rows_per_image: Some(h),
            },
        },
        wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        },
    );
    gpu.queue.submit([encoder.finish()]);
    let (tx, rx) = std::sync::mpsc::channel();
    buffer.map_async(wgpu::MapMode::Read, .., move |r| {
        let _ = tx.send(r);
    });
    gpu.wait()?;
    rx.recv()
        .map_err(|e| GpuError::Readback(e.to_string()))?
        .map_err(|e| GpuError::Readback(e.to_string()))?;
    let row = (w * bytes_per_texel) as usize;
    let mut out = Vec::with_capacity(row * h as usize);
    {
        let view = buffer
            .get_mapped_range(..)
            .map_err(|e| GpuError::Readback(e.to_string()))?;
        for y in 0..h as usize {
            let start = y * pitch as usize;
            out.extend_from_slice(&view[start..start + row]);
        }
    }
    buffer.unmap();
    Ok(out)
}

static TEST_GPU: OnceLock<Option<Gpu>> = OnceLock::new();

/// A process-wide headless device for tests.
///
/// Returns None (after printing a notice) when no adapter exists, so GPU tests skip on machines
/// without a driver, but **panics** when the `CI` environment variable is set: in CI the
/// software rasteriser must be installed and GPU tests must run.
pub fn test_gpu() -> Option<&'static Gpu> {
    let gpu = TEST_GPU.get_or_init(|| match Gpu::new_headless() {
        Ok(g) => {
            eprintln!("test GPU: {}", g.describe());
            Some(g)
        }
        Err(e) => {
            if std::env::var_os("CI").is_some() {
                panic!("CI is set but no GPU is available: {e}");
            }
            eprintln!("NOTICE: skipping GPU test: {e}");
            None
        }
    });
    gpu.as_ref()
}
