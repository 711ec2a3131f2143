//! Procedural learning: one-step Q-learning, updated every step.

/// Q(s,a) ← Q(s,a) + α (r + γ·max_a' Q(s',a') − Q(s,a)); with `next` = `None`
/// (a terminal step) there is no bootstrap term. Returns the new value.
pub fn q_update(q: &mut f32, reward: f32, next: Option<&[f32]>, alpha: f32, gamma: f32) -> f32 {
    let bootstrap = next.map_or(0.0, |row| {
        gamma * row.iter().copied().fold(f32::NEG_INFINITY, f32::max)
    });
    *q += alpha * (reward + bootstrap - *q);
    *q
}
