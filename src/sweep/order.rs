//! The order of a sweep's local runs: which pending variant starts next
//! and which solved one it is warm-started from.

use super::spec::Variant;

/// The next pending variant to start: one with a solved neighbour (the
/// nearest first); if none has one, the one farthest from every running
/// variant (`running`: their indices; seeds spread over the sweep, so
/// later runs find neighbours).
pub(super) fn pick_next(
    pending: &[usize],
    running: &[usize],
    solved: &[bool],
    variants: &[&Variant],
) -> Option<usize> {
    if pending.is_empty() {
        return None;
    }
    let mut best: Option<(usize, usize)> = None;
    for (i, &k) in pending.iter().enumerate() {
        if let Some(w) = nearest_solved(k, solved, variants) {
            let d = variants[k].distance(variants[w]);
            if best.is_none_or(|(_, bd)| d < bd) {
                best = Some((i, d));
            }
        }
    }
    if let Some((i, _)) = best {
        return Some(i);
    }
    if running.is_empty() {
        return Some(0);
    }
    let spread = |k: usize| {
        running
            .iter()
            .map(|&r| variants[k].distance(variants[r]))
            .min()
            .unwrap_or(usize::MAX)
    };
    (0..pending.len()).max_by_key(|&i| (spread(pending[i]), usize::MAX - i))
}

/// The nearest solved variant (fewest steps along the sweep; the earlier on
/// a tie).
pub(super) fn nearest_solved(k: usize, solved: &[bool], variants: &[&Variant]) -> Option<usize> {
    let mut best: Option<(usize, usize)> = None;
    for (w, v) in variants.iter().enumerate() {
        if w != k && solved[w] {
            let d = variants[k].distance(v);
            if best.is_none_or(|(_, bd)| d < bd) {
                best = Some((w, d));
            }
        }
    }
    best.map(|(w, _)| w)
}
