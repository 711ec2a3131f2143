//! How a message moves between a node's ports and its [`Slots`](crate::ring::Slots): copied into and out
//! of shared memory, or, for the frame (the one large message), lent: the sim renders
//! into a loaned sample that is then sent, and attention and the recorder read the
//! received sample where it lies. At 256² that saves two copies of 590 KB per step.

use crate::ipc::{Loan, Outbox, Received, SendError};
use crate::messages::{Frame, MAX_PIXELS, Message};
use crate::topics::{FrameStore, Slot, Slots};
use iceoryx2::prelude::ZeroCopySend;
use std::ops::{Deref, DerefMut};

/// How a message moves between a node's ports and its slots: copied, or (the frame,
/// the one large message) lent, so it is written and read where it lies in shared
/// memory.
pub trait Carry: Slot + ZeroCopySend + std::fmt::Debug {
    /// Copies a message into a slot or a loan: the whole message, or (a frame) the
    /// pixels in use.
    fn copy_into(&self, slot: &mut Self) {
        *slot = *self;
    }

    /// Puts a received message in its slot.
    fn put(m: Received<Self>, s: &mut NodeSlots) {
        m.copy_into(Self::slot(s));
    }

    /// Before a step that writes it: lends a loan to its slot, if it is lent.
    fn lend(_out: &Outbox<Self>, _s: &mut NodeSlots) -> Result<(), SendError> {
        Ok(())
    }

    /// Sends its slot, copied into a loaned sample.
    fn send(out: &Outbox<Self>, s: &mut NodeSlots) -> Result<(), SendError> {
        send_copy(out, Self::slot(s))
    }
}

/// Sends `m`, copied into a loaned sample.
pub fn send_copy<T: Carry>(out: &Outbox<T>, m: &T) -> Result<(), SendError> {
    out.send_with(|loan| {
        m.copy_into(loan);
        Ok::<(), std::convert::Infallible>(())
    })?
    .unwrap_or_else(|never| match never {});
    Ok(())
}

/// The frame's slot in a node: its own frame, or the shared memory lent for one step
/// (the loan the sim renders into, the sample attention and the recorder read).
pub struct FrameSlot {
    own: Box<Frame>,
    lent: Lent,
}

/// What a node lent a frame slot.
enum Lent {
    Nothing,
    Loan(Loan<Frame>),
    Received(Received<Frame>),
}

impl FrameStore for FrameSlot {
    fn fresh() -> Self {
        Self {
            own: Frame::boxed(),
            lent: Lent::Nothing,
        }
    }
}

impl Deref for FrameSlot {
    type Target = Frame;

    fn deref(&self) -> &Frame {
        match &self.lent {
            Lent::Nothing => &self.own,
            Lent::Loan(l) => l.payload(),
            Lent::Received(r) => r.payload(),
        }
    }
}

impl DerefMut for FrameSlot {
    /// A received frame is read-only: writing to it first copies it into the own frame.
    fn deref_mut(&mut self) -> &mut Frame {
        if let Lent::Received(r) = &self.lent {
            r.payload().copy_into(&mut self.own);
            self.lent = Lent::Nothing;
        }
        match &mut self.lent {
            Lent::Loan(l) => l.payload_mut(),
            _ => &mut self.own,
        }
    }
}

/// A node's slots: the ring's, with the frame lent from shared memory.
pub type NodeSlots = Slots<FrameSlot>;

impl Carry for Frame {
    fn copy_into(&self, slot: &mut Self) {
        let n = self.pixels().min(MAX_PIXELS);
        slot.header = self.header;
        (slot.width, slot.height, slot.reserved) = (self.width, self.height, self.reserved);
        (slot.yaw, slot.pitch) = (self.yaw, self.pitch);
        (slot.camera, slot.pioneer) = (self.camera, self.pioneer);
        slot.rgb[..3 * n].copy_from_slice(&self.rgb[..3 * n]);
        slot.depth[..n].copy_from_slice(&self.depth[..n]);
        slot.ids[..n].copy_from_slice(&self.ids[..n]);
    }

    fn put(m: Received<Self>, s: &mut NodeSlots) {
        s.frame.lent = Lent::Received(m);
    }

    fn lend(out: &Outbox<Self>, s: &mut NodeSlots) -> Result<(), SendError> {
        s.frame.lent = Lent::Loan(out.loan()?);
        Ok(())
    }

    fn send(out: &Outbox<Self>, s: &mut NodeSlots) -> Result<(), SendError> {
        match std::mem::replace(&mut s.frame.lent, Lent::Nothing) {
            Lent::Loan(loan) => out.send(loan),
            // No actor forwards a frame it received; one would go out as a copy.
            other => {
                s.frame.lent = other;
                send_copy(out, &*s.frame)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_frame_slot_copies_only_the_pixels_in_use() {
        let mut src = Frame::boxed();
        (src.width, src.height) = (2, 1);
        src.rgb[..6].copy_from_slice(&[1, 2, 3, 4, 5, 6]);
        src.rgb[6] = 9;
        src.depth[1] = 2.5;
        let mut dst = Frame::boxed();
        src.copy_into(&mut dst);
        assert_eq!(&dst.rgb[..7], &[1, 2, 3, 4, 5, 6, 0]);
        assert_eq!((dst.width, dst.height, dst.depth[1]), (2, 1, 2.5));
    }
}
