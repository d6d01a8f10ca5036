//! The device: an adapter asked for once, a device and queue, and wgpu's
//! validation errors caught as [`GpuError`] instead of panics.

use std::future::Future;
use std::sync::{Arc, Mutex};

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
/// preferred. Cheap to clone (the device and queue are shared handles), so
/// that one device serves many kernels.
#[derive(Clone, Debug)]
pub struct GpuContext {
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// The adapter's limits (the device is created with them).
    pub limits: wgpu::Limits,
    /// The adapter's name and driver, for reports.
    pub adapter: String,
    /// Errors outside any error scope (wgpu would panic on them), and the
    /// reason the device was lost: reported by the next [`GpuContext::checked`].
    uncaptured: Arc<Mutex<Option<String>>>,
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
        let uncaptured: Arc<Mutex<Option<String>>> = Arc::default();
        let sink = uncaptured.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            record(&sink, e.to_string());
        }));
        let sink = uncaptured.clone();
        device.set_device_lost_callback(move |reason, message| {
            record(&sink, format!("device lost ({reason:?}): {message}"));
        });
        Ok(GpuContext {
            device,
            queue,
            limits,
            adapter: name,
            uncaptured,
        })
    }

    /// Runs `work` with wgpu's internal, out-of-memory and validation errors
    /// caught: the first, or an error recorded outside any scope (a lost
    /// device), becomes [`GpuError::Failed`].
    pub fn checked<T>(&self, work: impl FnOnce() -> T) -> Result<T, GpuError> {
        let internal = self.device.push_error_scope(wgpu::ErrorFilter::Internal);
        let memory = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let validation = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let out = work();
        let errors = [
            block_on(validation.pop()),
            block_on(memory.pop()),
            block_on(internal.pop()),
        ];
        let first = errors.into_iter().flatten().next().map(|e| e.to_string());
        match first.or_else(|| self.take_uncaptured()) {
            Some(message) => Err(GpuError::Failed {
                adapter: self.adapter.clone(),
                message,
            }),
            None => Ok(out),
        }
    }

    /// The error recorded outside any scope since the last call, if any.
    pub fn take_uncaptured(&self) -> Option<String> {
        self.uncaptured
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .take()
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

/// Keeps the first error recorded.
fn record(sink: &Mutex<Option<String>>, message: String) {
    sink.lock()
        .unwrap_or_else(|p| p.into_inner())
        .get_or_insert(message);
}

fn block_on<F: Future>(f: F) -> F::Output {
    pollster::block_on(f)
}
