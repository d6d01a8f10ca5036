//! The device: an adapter asked for once, a device and queue, and wgpu's
//! validation errors caught as [`GpuError`] instead of panics.

use std::future::Future;

/// Why the GPU kernel cannot run.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum GpuError {
    /// No Vulkan, Metal or DX12 adapter answered.
    #[error(
        "no GPU adapter found ({0}). The gpu-hemicube kernel needs a Vulkan, Metal or DX12 \
         driver; on Debian or Ubuntu without a GPU, `apt-get install mesa-vulkan-drivers` \
         gives a software one (lavapipe). Or use the CPU kernel: --kernel hemicube"
    )]
    NoAdapter(String),
    /// The adapter refused a device with the limits the kernel needs.
    #[error("the GPU adapter `{adapter}` refused a device: {message}")]
    Device {
        /// The adapter's name.
        adapter: String,
        /// What wgpu said.
        message: String,
    },
    /// The scene or resolution exceeds what the adapter allows.
    #[error("{0}")]
    TooLarge(String),
    /// wgpu reported an error while the kernel ran.
    #[error("the GPU kernel failed on `{adapter}`: {message}")]
    Failed {
        /// The adapter's name.
        adapter: String,
        /// What wgpu said.
        message: String,
    },
}

/// A device and queue on the first adapter wgpu offers, high performance
/// preferred.
#[derive(Debug)]
pub struct GpuContext {
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// The adapter's limits (the device is created with them).
    pub limits: wgpu::Limits,
    /// The adapter's name and driver, for reports.
    pub adapter: String,
}

impl GpuContext {
    /// A device on any adapter of the native backends (Vulkan, Metal, DX12).
    pub fn new() -> Result<GpuContext, GpuError> {
        GpuContext::with_backends(wgpu::Backends::PRIMARY)
    }

    /// A device on an adapter of `backends` only; [`GpuError::NoAdapter`]
    /// when none answers (an empty set always gives that).
    pub fn with_backends(backends: wgpu::Backends) -> Result<GpuContext, GpuError> {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
        desc.backends = backends;
        let instance = wgpu::Instance::new(desc);
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: None,
            apply_limit_buckets: false,
        }))
        .map_err(|e| GpuError::NoAdapter(e.to_string()))?;
        let info = adapter.get_info();
        let name = format!("{} ({:?}, {})", info.name, info.backend, info.driver_info);
        let limits = adapter.limits();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("radiosity"),
            required_features: wgpu::Features::empty(),
            required_limits: limits.clone(),
            ..Default::default()
        }))
        .map_err(|e| GpuError::Device {
            adapter: name.clone(),
            message: e.to_string(),
        })?;
        Ok(GpuContext {
            device,
            queue,
            limits,
            adapter: name,
        })
    }

    /// Runs `work` with wgpu's validation and out-of-memory errors caught:
    /// the first becomes [`GpuError::Failed`].
    pub fn checked<T>(&self, work: impl FnOnce() -> T) -> Result<T, GpuError> {
        let memory = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let validation = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let out = work();
        let errors = [block_on(validation.pop()), block_on(memory.pop())];
        match errors.into_iter().flatten().next() {
            Some(e) => Err(GpuError::Failed {
                adapter: self.adapter.clone(),
                message: e.to_string(),
            }),
            None => Ok(out),
        }
    }

    /// Waits until the device has finished all submitted work.
    pub fn wait(&self) -> Result<(), GpuError> {
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map(|_| ())
            .map_err(|e| GpuError::Failed {
                adapter: self.adapter.clone(),
                message: e.to_string(),
            })
    }
}

fn block_on<F: Future>(f: F) -> F::Output {
    pollster::block_on(f)
}
