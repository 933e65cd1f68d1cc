//! The paper's baseline: motions between consecutive frames, in temporal order.

use super::Selection;

/// Frame pairs (0,1), (1,2), … for `frame_count` frames.
pub fn temporal(frame_count: usize) -> Selection {
    Selection {
        frames: (1..frame_count as u32).map(|j| (j - 1, j)).collect(),
        ..Selection::default()
    }
}
