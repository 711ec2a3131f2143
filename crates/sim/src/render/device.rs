//! Device setup: which backend a setting picks, the adapter among those it offers,
//! its device and queue, and the process's preparation for headless rendering.

use super::{BACKEND_ENV, RenderError};
use crate::config::{Backend, RenderConfig};

/// The backends to try for a setting, in order of preference.
fn backends_for(backend: Backend) -> Vec<wgpu::Backends> {
    match backend {
        Backend::Auto => vec![wgpu::Backends::VULKAN, wgpu::Backends::GL],
        Backend::Vulkan => vec![wgpu::Backends::VULKAN],
        Backend::Gl => vec![wgpu::Backends::GL],
    }
}

/// The backend setting after the `MARTA_BACKEND` override; a pin (see
/// [`RenderConfig::pin`]) beats both.
pub fn resolve_backend(config: &RenderConfig) -> Result<Backend, RenderError> {
    if let Some(p) = config.pin {
        return Ok(p);
    }
    match std::env::var(BACKEND_ENV) {
        Ok(v) if !v.is_empty() => v
            .parse::<Backend>()
            .map_err(|e| RenderError::BadBackendEnv(e.reason)),
        _ => Ok(config.backend),
    }
}

fn device_rank(t: wgpu::DeviceType) -> u8 {
    match t {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Cpu => 3,
        wgpu::DeviceType::Other => 4,
    }
}

/// Picks the best adapter: a real GPU over a software one, and among equals the
/// first backend in preference order.
pub(super) fn pick_adapter(backend: Backend) -> Result<wgpu::Adapter, RenderError> {
    let order = backends_for(backend);
    let all = order.iter().fold(wgpu::Backends::empty(), |a, b| a | *b);
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
        backends: all,
        flags: wgpu::InstanceFlags::empty(),
        memory_budget_thresholds: Default::default(),
        backend_options: Default::default(),
        display: None,
    });
    let mut candidates = Vec::new();
    for (pref, b) in order.iter().enumerate() {
        for a in pollster::block_on(instance.enumerate_adapters(*b)) {
            let rank = device_rank(a.get_info().device_type);
            candidates.push((rank, pref, a));
        }
    }
    candidates.sort_by_key(|(rank, pref, _)| (*rank, *pref));
    candidates
        .into_iter()
        .next()
        .map(|(_, _, a)| a)
        .ok_or_else(|| RenderError::NoAdapter {
            tried: order
                .iter()
                .map(|b| {
                    if *b == wgpu::Backends::VULKAN {
                        "vulkan"
                    } else {
                        "gl"
                    }
                })
                .collect::<Vec<_>>()
                .join(", "),
        })
}

/// The adapter the setting picks, and its device.
pub(super) fn open_device(
    render: &RenderConfig,
) -> Result<(wgpu::Device, wgpu::Queue, wgpu::AdapterInfo), RenderError> {
    let backend = resolve_backend(render)?;
    let adapter = pick_adapter(backend)?;
    let info = adapter.get_info();
    let reason = match backend {
        _ if render.pin.is_some() => "the backend stored with the run or recording",
        // On llvmpipe the two backends measured within run-to-run noise of each
        // other at 64² to 256², so auto has no resolution rule.
        Backend::Auto => "auto: a hardware GPU over a software one, then Vulkan over GL",
        Backend::Vulkan | Backend::Gl => "as set",
    };
    tracing::info!(
        backend = ?info.backend,
        adapter = %info.name,
        driver = %info.driver,
        reason,
        "renderer adapter"
    );
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("marta"),
        required_features: wgpu::Features::empty(),
        required_limits: adapter.limits(),
        ..Default::default()
    }))
    .map_err(|source| RenderError::Device {
        backend: format!("{:?}", info.backend),
        source,
    })?;
    Ok((device, queue, info))
}

/// Prepares the process for headless rendering; call it first thing in `main`, before
/// any other thread exists. Each variable is set only when the user has not set it:
/// - Mesa's Vulkan device-selection layer picks the GPU that drives the desktop by
///   connecting to Wayland, which prints "XDG_RUNTIME_DIR is invalid or not set" on a
///   machine without a session. marta picks its adapter itself (see
///   [`resolve_backend`]), so it turns that layer off (`NODEVICE_SELECT=1`, the
///   layer's own switch).
/// - llvmpipe, the software renderer, hands each frame to raster threads of its own
///   and waits for them (`LP_NUM_THREADS`, one per core by default). marta's frames are
///   small and its batches already keep a worker on every core, so the hand-offs cost
///   more than they give: marta has llvmpipe rasterise on the thread that submits
///   (`LP_NUM_THREADS=0`). The pixels are the same: each tile is drawn whole by one
///   thread either way. A real GPU ignores the variable.
pub fn prepare_headless_process() {
    for (name, value) in [("NODEVICE_SELECT", "1"), ("LP_NUM_THREADS", "0")] {
        if std::env::var_os(name).is_none() {
            // SAFETY: setting a variable races with other threads reading the
            // environment; callers run this before they start any thread.
            #[allow(unsafe_code)]
            unsafe {
                std::env::set_var(name, value);
            }
        }
    }
}
