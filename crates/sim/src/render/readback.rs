//! Reading a frame back: the layout of the readback buffer, the copies of the
//! targets into it, mapping it, and unpacking its rows into the output buffers.

use super::{ImageMut, RenderError, Renderer, unpack};

/// Rows of a buffer copy are padded to this many bytes.
const ROW_ALIGN: u32 = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;

pub(super) fn padded(bytes: u32) -> u32 {
    bytes.div_ceil(ROW_ALIGN) * ROW_ALIGN
}

impl Renderer {
    /// Copies the first `layers` layers of both targets into `readback` with two
    /// copies: every layer's colour rows, then every layer's depth rows.
    pub(super) fn encode_copies_of(
        &self,
        enc: &mut wgpu::CommandEncoder,
        color_tex: &wgpu::Texture,
        aux_tex: &wgpu::Texture,
        layers: u32,
        readback: &wgpu::Buffer,
    ) {
        let (w, h) = self.frame_size;
        let size = wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: layers,
        };
        for (tex, offset, row) in [
            (color_tex, 0, self.color_row),
            (aux_tex, self.aux_block(layers), self.aux_row),
        ] {
            enc.copy_texture_to_buffer(
                wgpu::TexelCopyTextureInfo {
                    texture: tex,
                    mip_level: 0,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::TexelCopyBufferInfo {
                    buffer: readback,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset,
                        bytes_per_row: Some(row),
                        rows_per_image: Some(h),
                    },
                },
                size,
            );
        }
    }

    /// Where the depth rows start in a readback of `layers` layers.
    fn aux_block(&self, layers: u32) -> u64 {
        readback_bytes(self.color_row, 0, self.frame_size.1, layers)
    }

    /// The size of a readback of `layers` layers.
    pub(super) fn readback_bytes(&self, layers: u32) -> u64 {
        readback_bytes(self.color_row, self.aux_row, self.frame_size.1, layers)
    }

    /// Maps `buffer` for reading and waits for it.
    pub(super) fn map_buffer(&self, buffer: &wgpu::Buffer) -> Result<(), RenderError> {
        self.map_state.request(buffer, wgpu::MapMode::Read);
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| RenderError::Readback(e.to_string()))?;
        if !self.map_state.is_mapped() {
            return Err(RenderError::Readback(
                "the buffer could not be mapped".into(),
            ));
        }
        Ok(())
    }

    /// Unpacks layer `layer` of a readback of `layers` layers into the output: rgb
    /// and id from the colour rows, depth bits from the auxiliary ones.
    pub(super) fn unpack_from(
        &self,
        data: &[u8],
        (layer, layers): (u32, u32),
        out: &mut ImageMut<'_>,
    ) -> Result<(), RenderError> {
        let (cr, ar) = (self.color_row as usize, self.aux_row as usize);
        let (w, h) = (self.frame_size.0 as usize, self.frame_size.1 as usize);
        if layer >= layers || (data.len() as u64) < self.readback_bytes(layers) {
            return Err(RenderError::Readback("the readback is too short".into()));
        }
        let color0 = layer as usize * cr * h;
        let aux0 = self.aux_block(layers) as usize + layer as usize * ar * h;
        // Rows without padding (widths of a multiple of 64) are one run of pixels.
        let (rows, w) = if cr == 4 * w && ar == 4 * w {
            (1, w * h)
        } else {
            (h, w)
        };
        for y in 0..rows {
            unpack::unpack_color(
                &data[color0 + y * cr..color0 + y * cr + 4 * w],
                &mut out.rgb[3 * w * y..3 * w * (y + 1)],
                &mut out.ids[y * w..(y + 1) * w],
            );
            // The target holds the f32's bits in native byte order: a plain copy.
            let depth: &mut [u8] = bytemuck::cast_slice_mut(&mut out.depth[y * w..(y + 1) * w]);
            depth.copy_from_slice(&data[aux0 + y * ar..aux0 + y * ar + 4 * w]);
        }
        Ok(())
    }
}

/// The bytes of a readback of `layers` layers of `h` rows: every layer's colour rows,
/// then every layer's depth rows.
pub(super) fn readback_bytes(color_row: u32, aux_row: u32, h: u32, layers: u32) -> u64 {
    u64::from(layers) * u64::from(color_row + aux_row) * u64::from(h)
}
