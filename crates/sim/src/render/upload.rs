//! The camera uniforms and box instances of one submission, packed on the CPU into a
//! mapped staging buffer and copied from it into the uniform and instance buffers
//! inside the frame's own command buffer. `queue.write_buffer` would stage every
//! write in a buffer it creates and frees and send a second command buffer with the
//! frame; the staging buffer here lives as long as the renderer and is mapped again
//! when the frame that read it is done.
//!
//! Each scene's uniform is bound by a bind group of its own at a fixed offset (no
//! dynamic offset) and its instances by a vertex-buffer slice, so a lone frame binds
//! exactly what it did with a buffer of each kind to itself.

use super::RenderError;
use super::camera::{Intrinsics, outside_frustum, view_matrix};
use super::map::MapState;
use super::{MAX_BOXES, SceneBox};
use bytemuck::{Pod, Zeroable};
use rapier3d::glamx::Mat4;
use rapier3d::math::{Pose, Vec3};

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub(super) struct Instance {
    model: [[f32; 4]; 4],
    color: [f32; 4],
    id: u32,
    _pad: [u32; 3],
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(super) struct CameraUniform {
    view_proj: [[f32; 4]; 4],
    view: [[f32; 4]; 4],
    light: [f32; 4],
}

/// Where one scene's data lies in the upload buffers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Slot {
    /// The scene's place in the submission: its uniform's bind group.
    pub scene: usize,
    /// Byte offset of the first instance: where the vertex buffer starts.
    pub instances_at: u64,
    /// Number of instances.
    pub count: u32,
}

/// A submission's uniforms and instances as bytes, each uniform at an offset the
/// device can bind.
#[derive(Debug)]
pub(super) struct Packed {
    uniforms: Vec<u8>,
    instances: Vec<Instance>,
    slots: Vec<Slot>,
    /// Bytes from one scene's uniform to the next: the uniform's size rounded up to
    /// the device's alignment of uniform offsets.
    stride: usize,
}

impl Packed {
    fn new(align: usize, scenes: usize) -> Self {
        let stride = size_of::<CameraUniform>().next_multiple_of(align.max(1));
        Self {
            uniforms: Vec::with_capacity(scenes * stride),
            instances: Vec::with_capacity(scenes * MAX_BOXES),
            slots: Vec::with_capacity(scenes),
            stride,
        }
    }

    /// Forgets the scenes pushed so far.
    pub fn clear(&mut self) {
        self.uniforms.clear();
        self.instances.clear();
        self.slots.clear();
    }

    /// Adds one scene's uniform and instances; returns where they lie.
    pub fn push(
        &mut self,
        uniform: &CameraUniform,
        instances: impl IntoIterator<Item = Instance>,
    ) -> Slot {
        let scene = self.slots.len();
        self.uniforms.resize(scene * self.stride, 0);
        self.uniforms.extend_from_slice(bytemuck::bytes_of(uniform));
        let first = self.instances.len();
        self.instances.extend(instances);
        let slot = Slot {
            scene,
            instances_at: (first * size_of::<Instance>()) as u64,
            count: (self.instances.len() - first) as u32,
        };
        self.slots.push(slot);
        slot
    }

    /// The scenes pushed since the last clear, in order.
    pub fn slots(&self) -> &[Slot] {
        &self.slots
    }

    /// Where scene `k`'s uniform starts.
    fn uniform_at(&self, k: usize) -> usize {
        k * self.stride
    }
}

/// The GPU buffers of a submission's uniforms and instances, with a bind group per
/// scene, and the staging buffer they are copied from.
pub(super) struct Upload {
    uniforms: wgpu::Buffer,
    instances: wgpu::Buffer,
    bind_groups: Vec<wgpu::BindGroup>,
    /// Mappable copy source: uniforms at 0, instances at `instances_from`.
    staging: wgpu::Buffer,
    instances_from: u64,
    /// Where the staging buffer's map stands.
    map: MapState,
    /// What the next copy sends.
    pub packed: Packed,
}

impl Upload {
    /// An upload for at most `scenes` scenes, each uniform bound through `layout`.
    pub fn new(device: &wgpu::Device, layout: &wgpu::BindGroupLayout, scenes: usize) -> Self {
        let scenes = scenes.max(1);
        let align = device.limits().min_uniform_buffer_offset_alignment as usize;
        let packed = Packed::new(align, scenes);
        let uniform_bytes = (scenes * packed.stride) as u64;
        let instance_bytes = (scenes * MAX_BOXES * size_of::<Instance>()) as u64;
        let buffer = |label, size, usage, mapped_at_creation| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage,
                mapped_at_creation,
            })
        };
        let into = wgpu::BufferUsages::COPY_DST;
        let uniforms = buffer(
            "camera uniforms",
            uniform_bytes,
            wgpu::BufferUsages::UNIFORM | into,
            false,
        );
        let instances = buffer(
            "instances",
            instance_bytes,
            wgpu::BufferUsages::VERTEX | into,
            false,
        );
        let staging = buffer(
            "upload staging",
            uniform_bytes + instance_bytes,
            wgpu::BufferUsages::MAP_WRITE | wgpu::BufferUsages::COPY_SRC,
            true,
        );
        let bind_groups = (0..scenes)
            .map(|k| {
                device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("camera"),
                    layout,
                    entries: &[wgpu::BindGroupEntry {
                        binding: 0,
                        resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                            buffer: &uniforms,
                            offset: packed.uniform_at(k) as u64,
                            size: wgpu::BufferSize::new(size_of::<CameraUniform>() as u64),
                        }),
                    }],
                })
            })
            .collect();
        Self {
            uniforms,
            instances,
            bind_groups,
            staging,
            instances_from: uniform_bytes,
            map: MapState::new(true),
            packed,
        }
    }

    /// Fills the staging buffer with everything pushed since the last clear, unmaps
    /// it and records its copies into the uniform and instance buffers. Call
    /// [`Upload::remap`] once the submission that holds `enc` is sent.
    pub fn encode(&self, enc: &mut wgpu::CommandEncoder) -> Result<(), RenderError> {
        if !self.map.is_mapped() {
            return Err(RenderError::Upload(
                "the upload staging buffer could not be mapped".into(),
            ));
        }
        let parts = [
            (0, &self.uniforms, self.packed.uniforms.as_slice()),
            (
                self.instances_from,
                &self.instances,
                bytemuck::cast_slice(&self.packed.instances),
            ),
        ];
        for (at, _, bytes) in parts.iter().filter(|p| !p.2.is_empty()) {
            let mut view = self
                .staging
                .get_mapped_range_mut(*at..*at + bytes.len() as u64)
                .map_err(|e| RenderError::Upload(e.to_string()))?;
            view.copy_from_slice(bytes);
        }
        self.staging.unmap();
        self.map.unmapped();
        for (at, to, bytes) in parts.iter().filter(|p| !p.2.is_empty()) {
            enc.copy_buffer_to_buffer(&self.staging, *at, to, 0, bytes.len() as u64);
        }
        Ok(())
    }

    /// Asks for the staging buffer to be mapped again; the device's next wait for
    /// the submission that copies from it maps it.
    pub fn remap(&self) {
        self.map.request(&self.staging, wgpu::MapMode::Write);
    }

    /// The instance buffer, for the vertex slices of the scenes.
    pub fn instances(&self) -> &wgpu::Buffer {
        &self.instances
    }

    /// The bind group of scene `slot`'s camera uniform.
    pub fn bind_group(&self, slot: Slot) -> &wgpu::BindGroup {
        &self.bind_groups[slot.scene]
    }
}

/// Packs `scene` seen from `camera` into the submission: its camera uniform and the
/// instances of the boxes in view.
pub(super) fn pack_scene(
    intrinsics: &Intrinsics,
    scene: &[SceneBox],
    camera: &Pose,
    packed: &mut Packed,
) -> Result<Slot, RenderError> {
    if scene.len() > MAX_BOXES {
        return Err(RenderError::TooManyBoxes(scene.len()));
    }
    let view = view_matrix(camera);
    let view_proj = intrinsics.projection() * view;
    let light = Vec3::new(0.3, 0.5, 0.8).normalize();
    let uniform = CameraUniform {
        view_proj: view_proj.to_cols_array_2d(),
        view: view.to_cols_array_2d(),
        light: [light.x, light.y, light.z, 0.0],
    };
    // A box wholly outside the view draws no pixel, so leaving it out keeps the
    // frame's bits and spares llvmpipe its vertices.
    let in_view = scene.iter().filter_map(|b| {
        let m = b.pose.to_mat4() * Mat4::from_scale(b.half_extents);
        (!outside_frustum(&(view_proj * m))).then(|| Instance {
            model: m.to_cols_array_2d(),
            color: [b.color[0], b.color[1], b.color[2], 1.0],
            id: u32::from(b.id),
            _pad: [0; 3],
        })
    });
    Ok(packed.push(&uniform, in_view))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn uniform(k: f32) -> CameraUniform {
        CameraUniform {
            view_proj: [[k; 4]; 4],
            view: [[k; 4]; 4],
            light: [k; 4],
        }
    }

    fn instance(id: u32) -> Instance {
        Instance {
            model: [[1.0; 4]; 4],
            color: [0.5; 4],
            id,
            _pad: [0; 3],
        }
    }

    #[test]
    fn each_scene_lies_where_its_slot_says_with_its_uniform_aligned() {
        let align = 256;
        let mut p = Packed::new(align, 3);
        let scenes: Vec<(f32, Vec<Instance>)> = [(1.0, 3), (2.0, 0), (3.0, MAX_BOXES)]
            .into_iter()
            .map(|(k, n)| (k, (0..n as u32).map(instance).collect()))
            .collect();
        for (k, inst) in &scenes {
            p.push(&uniform(*k), inst.iter().copied());
        }
        assert!(p.uniforms.len() <= scenes.len() * p.stride);
        for (slot, (k, inst)) in p.slots().iter().zip(&scenes) {
            let at = p.uniform_at(slot.scene);
            assert_eq!(at % align, 0);
            let u: CameraUniform =
                bytemuck::pod_read_unaligned(&p.uniforms[at..at + size_of::<CameraUniform>()]);
            assert_eq!(u.light[0], *k);
            let from = slot.instances_at as usize / size_of::<Instance>();
            let got = &p.instances[from..from + inst.len()];
            assert_eq!(slot.count as usize, inst.len());
            assert!(got.iter().zip(inst).all(|(a, b)| a.id == b.id));
        }
    }

    #[test]
    fn a_clear_starts_the_next_submission_at_the_front() {
        let mut p = Packed::new(64, 2);
        p.push(&uniform(1.0), [instance(7)]);
        p.clear();
        let s = p.push(&uniform(2.0), []);
        assert_eq!((s.scene, s.instances_at, p.slots().len()), (0, 0, 1));
    }
}
