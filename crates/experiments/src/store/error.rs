//! Errors that every layer raises, and the exit code each one means.

/// Bad input from the user (a path, a flag value): exit code 2.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct InputError(pub String);

/// A run stopped by Ctrl-C or SIGTERM: exit code 130.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct Interrupted(pub String);

/// The process exit code for an error: 2 for bad input, 130 for an interrupted run,
/// 1 for anything else.
pub fn exit_code(err: &anyhow::Error) -> u8 {
    if err.chain().any(|e| e.is::<Interrupted>()) {
        return 130;
    }
    let bad_input = err.chain().any(|e| {
        e.is::<super::config::ConfigError>()
            || e.is::<marta_attention::AttentionConfigError>()
            || e.is::<InputError>()
            || e.is::<marta_cognition::CognitionConfigError>()
            || e.is::<marta_sim::IdentityError>()
            || matches!(
                e.downcast_ref::<marta_sim::RenderError>(),
                Some(marta_sim::RenderError::BadBackendEnv(_))
            )
    });
    if bad_input { 2 } else { 1 }
}
