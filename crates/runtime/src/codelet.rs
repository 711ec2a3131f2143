//! The codelet interface: one `process(input, output)` per actor, as CST codelets read
//! and write memory objects. Outputs are filled in place, so a transport can hand a
//! codelet a loaned shared-memory sample.

use crate::messages::{AttentionControl, Body, Command, Frame, MessageError, Salience, StepLog};

/// An error raised outside the runtime (a sink, a hook, an actor's body), kept whole
/// so that its causes stay readable.
pub type BoxError = Box<dyn std::error::Error + Send + Sync + 'static>;

/// Why a codelet could not process its input.
#[derive(Debug, thiserror::Error)]
pub enum CodeletError {
    /// A received message was not what this build expects.
    #[error(transparent)]
    Message(#[from] MessageError),
    /// The codelet's own logic failed.
    #[error("{codelet}: {reason}")]
    Failed {
        /// Which codelet.
        codelet: &'static str,
        /// What went wrong.
        reason: String,
    },
}

impl CodeletError {
    /// A failure of `codelet` with a reason.
    pub fn failed(codelet: &'static str, reason: impl ToString) -> Self {
        Self::Failed {
            codelet,
            reason: reason.to_string(),
        }
    }
}

/// An actor: reads its inputs, writes its outputs.
pub trait Codelet {
    /// Name for logs and service names.
    const NAME: &'static str;
    /// What it reads (references to received messages).
    type Input<'a>;
    /// What it writes (mutable references to the messages it publishes).
    type Output<'a>;
    /// Handles one set of inputs.
    fn process(
        &mut self,
        input: Self::Input<'_>,
        output: Self::Output<'_>,
    ) -> Result<(), CodeletError>;
}

/// The sim actor's codelet shape: a command in, a frame and the body out.
pub trait SimActor:
    for<'a> Codelet<Input<'a> = &'a Command, Output<'a> = (&'a mut Frame, &'a mut Body)>
{
}
impl<T> SimActor for T where
    T: for<'a> Codelet<Input<'a> = &'a Command, Output<'a> = (&'a mut Frame, &'a mut Body)>
{
}

/// The attention actor's codelet shape: a frame and the control in, salience out.
pub trait AttentionActor:
    for<'a> Codelet<Input<'a> = (&'a Frame, &'a AttentionControl), Output<'a> = &'a mut Salience>
{
}
impl<T> AttentionActor for T where
    T: for<'a> Codelet<
            Input<'a> = (&'a Frame, &'a AttentionControl),
            Output<'a> = &'a mut Salience,
        >
{
}

/// The cognition actor's codelet shape: salience and the body in; command, control and log
/// out.
pub trait CognitionActor:
    for<'a> Codelet<
        Input<'a> = (&'a Salience, &'a Body),
        Output<'a> = (&'a mut Command, &'a mut AttentionControl, &'a mut StepLog),
    >
{
}
impl<T> CognitionActor for T where
    T: for<'a> Codelet<
            Input<'a> = (&'a Salience, &'a Body),
            Output<'a> = (&'a mut Command, &'a mut AttentionControl, &'a mut StepLog),
        >
{
}
