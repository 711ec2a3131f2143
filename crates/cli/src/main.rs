//! `marta`: run Marta's developmental-robotics experiments.

/// mimalloc instead of the system allocator: rapier's solver and wgpu's encoders
/// allocate on every step, and glibc's malloc and free took about 5% of a batch's
/// samples. Allocation never reaches a result, so the bits are the same.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> std::process::ExitCode {
    one_tensor_thread();
    std::process::ExitCode::from(marta_cli::main_with(std::env::args_os()))
}

/// The network learner's matrices are small: candle runs them fastest on one thread
/// (it reads `RAYON_NUM_THREADS`, which child actors inherit). Its bits do not depend
/// on the count, so a user's own setting is kept.
fn one_tensor_thread() {
    if std::env::var_os("RAYON_NUM_THREADS").is_none() {
        // SAFETY: nothing else runs yet: no thread exists that could read the
        // environment while it is written.
        #[allow(unsafe_code)]
        unsafe {
            std::env::set_var("RAYON_NUM_THREADS", "1");
        }
    }
}
