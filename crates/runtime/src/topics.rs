//! The ring's topics, declared once: each topic's message type and its slot. From
//! this one list come the ring's [`Slots`], each message's [`Slot`], and (with the
//! `ipc` feature) a node's ports, one per topic, and how each message is carried
//! (copied, or, the frame, lent). Adding a topic is a line here, its message type
//! and its graph rows.

use crate::graph::Topic;
use crate::messages::*;

/// Where a slot's frame lives: a box of its own (direct calls), or memory a node lends
/// it for a step (over iceoryx2, so the one large message is never copied).
pub trait FrameStore: std::ops::DerefMut<Target = Frame> + 'static {
    /// An empty frame.
    fn fresh() -> Self;
}

impl FrameStore for Box<Frame> {
    fn fresh() -> Self {
        Frame::boxed()
    }
}

/// A message type that has a slot in [`Slots`].
pub trait Slot: Message {
    /// Its slot.
    fn slot<F: FrameStore>(slots: &mut Slots<F>) -> &mut Self;
}

macro_rules! topics {
    (
        copied { $( $(#[$cdoc:meta])* $ctopic:ident => $cfield:ident : $ct:ty, )* }
        lent { $(#[$ldoc:meta])* $ltopic:ident => $lfield:ident : $lt:ty, }
    ) => {
        /// The ring's messages, one slot per topic (the hello and the settled are a
        /// node's, not a step's).
        pub struct Slots<F = Box<Frame>> {
            $( $(#[$cdoc])* pub $cfield: Box<$ct>, )*
            $(#[$ldoc])* pub $lfield: F,
        }

        impl<F: FrameStore> Default for Slots<F> {
            fn default() -> Self {
                Self {
                    $( $cfield: <$ct>::boxed(), )*
                    $lfield: F::fresh(),
                }
            }
        }

        impl<F: FrameStore> Slots<F> {
            /// The header of the message in `topic`'s slot (a topic without a slot,
            /// which the graph never makes a trigger or a partner, gives the log's).
            pub fn header(&self, topic: Topic) -> &Header {
                match topic {
                    $( Topic::$ctopic => self.$cfield.header(), )*
                    Topic::$ltopic => self.$lfield.header(),
                    _ => self.log.header(),
                }
            }

            /// Whether `topic` has a slot.
            pub fn has(topic: Topic) -> bool {
                matches!(topic, $( Topic::$ctopic )|* | Topic::$ltopic)
            }
        }

        $( impl Slot for $ct {
            fn slot<F: FrameStore>(slots: &mut Slots<F>) -> &mut Self {
                &mut slots.$cfield
            }
        } )*

        impl Slot for $lt {
            fn slot<F: FrameStore>(slots: &mut Slots<F>) -> &mut Self {
                &mut slots.$lfield
            }
        }

        $( #[cfg(feature = "ipc")] impl crate::carry::Carry for $ct {} )*

        /// A node's ports, one per topic of the ring, opened as its graph row declares.
        #[cfg(feature = "ipc")]
        pub(crate) struct Ports {
            $( $cfield: crate::node::Port<$ct>, )*
            $lfield: crate::node::Port<$lt>,
        }

        #[cfg(feature = "ipc")]
        impl Ports {
            /// Opens, on `ep`, the ports of `actor`'s row.
            pub(crate) fn open_all(
                ep: &crate::ipc::Endpoint,
                actor: crate::graph::Actor,
            ) -> Result<Self, crate::ipc::OpenError> {
                Ok(Self {
                    $( $cfield: crate::node::Port::open(ep, actor)?, )*
                    $lfield: crate::node::Port::open(ep, actor)?,
                })
            }

            /// The port of `topic`; `None` for a topic without a slot.
            pub(crate) fn port(&mut self, topic: Topic) -> Option<&mut dyn crate::node::AnyPort> {
                match topic {
                    $( Topic::$ctopic => Some(&mut self.$cfield), )*
                    Topic::$ltopic => Some(&mut self.$lfield),
                    _ => None,
                }
            }
        }
    };
}

topics! {
    copied {
        /// Cognition's (or the launcher's) command to the sim.
        Command => command: Command,
        /// The body after the step.
        Body => body: Body,
        /// Attention's maps and winner.
        Salience => salience: Salience,
        /// Emphasis and goals for attention.
        Control => control: AttentionControl,
        /// Cognition's record of the step.
        StepLog => log: StepLog,
    }
    lent {
        /// What the camera saw.
        Frame => frame: Frame,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::graph::GRAPH;

    #[test]
    fn every_trigger_and_partner_has_a_slot() {
        for s in GRAPH {
            assert!(Slots::<Box<Frame>>::has(s.trigger), "{:?}", s.actor);
            for p in s.partners {
                assert!(Slots::<Box<Frame>>::has(p.topic), "{:?}", p.topic);
            }
        }
        assert!(!Slots::<Box<Frame>>::has(Topic::Hello));
    }

    #[test]
    fn a_slot_holds_its_topics_message() {
        let mut s: Slots = Slots::default();
        StepLog::slot(&mut s).stamp(4, 5);
        assert_eq!(s.header(Topic::StepLog).step, 5);
        Frame::slot(&mut s).stamp(4, 6);
        assert_eq!(s.header(Topic::Frame).step, 6);
    }
}
