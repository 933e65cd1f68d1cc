//! The tf tree of a bag: every parent → child transform seen on `/tf` and `/tf_static`, and
//! the transform between any two connected frames composed along the tree at each stamp, as
//! tf2's `lookupTransform` does (static edges fixed, moving edges interpolated: linear
//! translation, slerp).

use std::collections::{BTreeMap, BTreeSet};

use nalgebra::Isometry3;

use crate::pose::interpolate_pose;

/// Most transforms kept from a bag's tf (64 bytes each, up to twice that while a series
/// grows): a robot of 30 frames at 100 Hz for 20 minutes. Past it the bag is refused with this
/// number rather than filling memory.
pub const MAX_TF_SAMPLES: usize = 4_000_000;

/// Most frames in a bag's tf: a robot and its sensors have hundreds; beyond this the tree
/// is no robot's, and walking it would take the time of its square.
pub const MAX_TF_FRAMES: usize = 10_000;

/// Poses by stamp, seconds.
pub type Stamped = Vec<(f64, Isometry3<f64>)>;

/// One edge of the tree: the child's pose in its parent.
#[derive(Debug, Default)]
struct Edge {
    parent: String,
    /// From `/tf_static`: the latest value, which tf2 uses at every time.
    fixed: Option<Isometry3<f64>>,
    /// From `/tf`: (stamp, parent_from_child), in arrival order until [`TfTree::finish`].
    moving: Vec<(f64, Isometry3<f64>)>,
    /// Other parents the child was published under, which tf2 would switch between.
    other_parents: BTreeSet<String>,
}

/// The transforms of a bag by child frame.
#[derive(Debug, Default)]
pub struct TfTree {
    edges: BTreeMap<String, Edge>,
    samples: usize,
}

impl TfTree {
    /// Adds one transform `parent_from_child`. Fails past [`MAX_TF_SAMPLES`].
    pub fn add(
        &mut self,
        parent: &str,
        child: &str,
        stamp_s: f64,
        parent_from_child: Isometry3<f64>,
        is_static: bool,
    ) -> std::result::Result<(), String> {
        if self.samples >= MAX_TF_SAMPLES {
            return Err(format!(
                "its tf holds more than {MAX_TF_SAMPLES} transforms, the most handeye keeps: cut \
                 the bag to the calibration's minutes (`ros2 bag convert` with start and end \
                 times)"
            ));
        }
        if !self.edges.contains_key(child) && self.edges.len() >= MAX_TF_FRAMES {
            return Err(format!(
                "its tf names more than {MAX_TF_FRAMES} child frames, the most handeye reads: no \
                 robot has that many; check what publishes to /tf"
            ));
        }
        let edge = self.edges.entry(child.to_string()).or_default();
        if edge.parent.is_empty() {
            edge.parent = parent.to_string();
        } else if edge.parent != parent {
            edge.other_parents.insert(parent.to_string());
            return Ok(());
        }
        self.samples += 1;
        if is_static {
            edge.fixed = Some(parent_from_child);
        } else {
            edge.moving.push((stamp_s, parent_from_child));
        }
        Ok(())
    }

    /// Sorts every moving edge by stamp and drops repeated stamps (tf's TF_REPEATED_DATA),
    /// keeping the first. Returns how many were dropped.
    pub fn finish(&mut self) -> usize {
        let mut dropped = 0;
        for edge in self.edges.values_mut() {
            edge.moving.sort_by(|a, b| a.0.total_cmp(&b.0));
            let before = edge.moving.len();
            edge.moving.dedup_by(|later, earlier| later.0 == earlier.0);
            dropped += before - edge.moving.len();
        }
        dropped
    }

    /// Every frame named in the tree, parents and children.
    pub fn frames(&self) -> BTreeSet<&str> {
        let mut frames = BTreeSet::new();
        for (child, edge) in &self.edges {
            frames.insert(child.as_str());
            frames.insert(edge.parent.as_str());
            frames.extend(edge.other_parents.iter().map(String::as_str));
        }
        frames
    }

    /// The chain from `frame` up to its tree's root: the frames whose edges lead there, the
    /// frame itself first (a cycle, which tf2 refuses too, ends the chain).
    fn chain(&self, frame: &str) -> Vec<String> {
        let mut chain = vec![frame.to_string()];
        let mut seen: std::collections::HashSet<&str> = [frame].into();
        let mut at = frame;
        while let Some(edge) = self.edges.get(at) {
            if !seen.insert(edge.parent.as_str()) {
                // A loop: the chain ends with the frame it came back to, which has an edge.
                chain.push(edge.parent.clone());
                break;
            }
            chain.push(edge.parent.clone());
            at = &edge.parent;
        }
        chain
    }

    /// The frame where a chain loops back onto itself, if it does.
    fn loops(&self, chain: &[String]) -> Option<String> {
        let last = chain.last()?;
        (chain.len() > 1 && chain[..chain.len() - 1].contains(last)).then(|| last.clone())
    }

    /// The edges from the first frame of `chain` up to `common`, as (child, edge, the longest
    /// gap interpolated across).
    fn edges_up<'a>(&'a self, chain: &'a [String], common: &str) -> Vec<(&'a str, &'a Edge, f64)> {
        chain
            .iter()
            .take_while(|f| *f != common)
            .filter_map(|f| {
                self.edges
                    .get(f)
                    .map(|e| (f.as_str(), e, max_interval(&e.moving)))
            })
            .collect()
    }

    /// `target_from_source` at every stamp of the busiest moving edge between them, each other
    /// moving edge interpolated there; stamps outside another moving edge's samples, or in a
    /// gap of it longer than five of its median intervals, are left out (their count is
    /// returned).
    pub fn lookup(
        &self,
        target: &str,
        source: &str,
    ) -> std::result::Result<(Stamped, usize), String> {
        let known = self.frames();
        for frame in [target, source] {
            if !known.contains(frame) {
                let list: Vec<&str> = known.iter().copied().take(30).collect();
                let more = if known.len() > 30 { ", …" } else { "" };
                return Err(format!(
                    "no tf frame `{frame}` in the bag; its frames are {}{more} (`handeye bag \
                     info` lists the frame pairs)",
                    if list.is_empty() {
                        "none".to_string()
                    } else {
                        list.join(", ")
                    }
                ));
            }
        }
        if target == source {
            return Err(format!(
                "`{target}:{source}` names one frame twice: give the two frames whose \
                 transform moves, such as base_link:tool0"
            ));
        }
        let up_target = self.chain(target);
        let up_source = self.chain(source);
        if let Some(frame) = self.loops(&up_target).or_else(|| self.loops(&up_source)) {
            return Err(format!(
                "the tf frames above `{target}` or `{source}` form a loop through `{frame}`: \
                 tf2 refuses a tree with a loop; check which publisher sends it"
            ));
        }
        // A frame under two parents makes the tree ambiguous wherever it is on the way.
        for frame in up_target.iter().chain(&up_source) {
            if let Some(edge) = self.edges.get(frame)
                && let Some(other) = edge.other_parents.first()
            {
                return Err(format!(
                    "the frame `{frame}` is published under two parents, `{}` and `{other}`: \
                     tf2 would switch between them; record one tree",
                    edge.parent
                ));
            }
        }
        let above_source: std::collections::HashSet<&String> = up_source.iter().collect();
        let Some(common) = up_target.iter().find(|f| above_source.contains(f)) else {
            return Err(format!(
                "`{target}` and `{source}` are in separate tf trees (rooted at `{}` and `{}`): \
                 no published transform connects them",
                up_target.last().map_or(target, String::as_str),
                up_source.last().map_or(source, String::as_str)
            ));
        };
        // Edges from each frame up to the common ancestor, as (child, edge, longest gap
        // interpolated across).
        let from_target = self.edges_up(&up_target, common);
        let from_source = self.edges_up(&up_source, common);
        let clock = from_target
            .iter()
            .chain(&from_source)
            .map(|(_, e, _)| *e)
            .filter(|e| e.fixed.is_none())
            .max_by_key(|e| e.moving.len())
            .filter(|e| !e.moving.is_empty());
        let Some(clock) = clock else {
            return Err(format!(
                "`{target}:{source}` is static (only /tf_static publishes the frames between \
                 them): hand-eye calibration needs the chain that moves, such as the robot's \
                 base to its flange"
            ));
        };
        let at = |edge: &Edge, limit: f64, t: f64| -> Option<Isometry3<f64>> {
            if let Some(fixed) = edge.fixed {
                return Some(fixed);
            }
            let s = &edge.moving;
            let after = s.partition_point(|(u, _)| *u < t);
            let (t1, p1) = s.get(after)?;
            if *t1 == t {
                return Some(*p1);
            }
            let (t0, p0) = s.get(after.checked_sub(1)?)?;
            if t1 - t0 > limit {
                return None;
            }
            Some(interpolate_pose(p0, p1, (t - t0) / (t1 - t0)))
        };
        let up = |edges: &[(&str, &Edge, f64)], t: f64| -> Option<Isometry3<f64>> {
            // common_from_frame = common_from_parent * parent_from_frame, walking up.
            let mut common_from_frame = Isometry3::identity();
            for (_, edge, limit) in edges {
                common_from_frame = at(edge, *limit, t)? * common_from_frame;
            }
            Some(common_from_frame)
        };
        let mut out = Vec::with_capacity(clock.moving.len());
        let mut skipped = 0;
        for &(t, _) in &clock.moving {
            match (up(&from_target, t), up(&from_source, t)) {
                (Some(common_from_target), Some(common_from_source)) => {
                    out.push((t, common_from_target.inverse() * common_from_source));
                }
                _ => skipped += 1,
            }
        }
        Ok((out, skipped))
    }

    /// Every parent → child pair with how many transforms it had, whether they were static,
    /// and their rate, in the order of the children's names.
    pub fn pairs(&self) -> Vec<(String, String, usize, bool, Option<f64>)> {
        self.edges
            .iter()
            .map(|(child, e)| {
                let n = e.moving.len() + usize::from(e.fixed.is_some());
                let rate = match (e.moving.first(), e.moving.last()) {
                    (Some(a), Some(b)) if b.0 > a.0 => {
                        Some((e.moving.len() - 1) as f64 / (b.0 - a.0))
                    }
                    _ => None,
                };
                (e.parent.clone(), child.clone(), n, e.fixed.is_some(), rate)
            })
            .collect()
    }

    /// The frames no edge leads further up from (the roots of the trees).
    pub fn roots(&self) -> BTreeSet<&str> {
        self.edges
            .values()
            .map(|e| e.parent.as_str())
            .filter(|p| !self.edges.contains_key(*p))
            .collect()
    }
}

/// Five median intervals of a sorted series: longer gaps are not interpolated across.
fn max_interval(series: &[(f64, Isometry3<f64>)]) -> f64 {
    let mut gaps: Vec<f64> = series.windows(2).map(|w| w[1].0 - w[0].0).collect();
    if gaps.is_empty() {
        return f64::INFINITY;
    }
    let mid = gaps.len() / 2;
    let (_, median, _) = gaps.select_nth_unstable_by(mid, f64::total_cmp);
    5.0 * *median
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion, Vector3};

    fn pose(angle: f64, x: f64) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(x, 0.1 * angle, 0.3),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), angle),
        )
    }

    #[test]
    fn a_chain_through_a_static_edge_composes_in_order() {
        let mut tree = TfTree::default();
        let flange = pose(0.2, 0.08);
        tree.add("link_6", "tool0", 0.0, flange, true).unwrap();
        for k in 0..10 {
            let t = k as f64 * 0.01;
            tree.add("base", "link_3", t, pose(0.1 * k as f64, 1.0), false)
                .unwrap();
            tree.add("link_3", "link_6", t, pose(-0.05 * k as f64, 0.5), false)
                .unwrap();
        }
        tree.finish();
        let (stream, skipped) = tree.lookup("base", "tool0").unwrap();
        assert_eq!((stream.len(), skipped), (10, 0));
        for (k, (t, base_from_tool0)) in stream.iter().enumerate() {
            assert!((t - k as f64 * 0.01).abs() < 1e-15);
            let expected = pose(0.1 * k as f64, 1.0) * pose(-0.05 * k as f64, 0.5) * flange;
            assert!(
                (base_from_tool0.to_matrix() - expected.to_matrix())
                    .abs()
                    .max()
                    < 1e-12
            );
        }
        // The other way round is the inverse, and a sibling path goes through the ancestor.
        let (back, _) = tree.lookup("tool0", "base").unwrap();
        let there = stream[3].1 * back[3].1;
        assert!(
            (there.to_matrix() - Isometry3::identity().to_matrix())
                .abs()
                .max()
                < 1e-12
        );
        let (across, _) = tree.lookup("link_6", "link_3").unwrap();
        let expected = pose(-0.05 * 3.0, 0.5).inverse();
        assert!((across[3].1.to_matrix() - expected.to_matrix()).abs().max() < 1e-12);
    }

    #[test]
    fn missing_frames_separate_trees_and_static_chains_are_named() {
        let mut tree = TfTree::default();
        tree.add("base", "tool0", 0.0, pose(0.0, 0.0), false)
            .unwrap();
        tree.add("base", "tool0", 1.0, pose(0.1, 0.0), false)
            .unwrap();
        tree.add("camera", "target", 0.0, pose(0.0, 0.0), false)
            .unwrap();
        tree.add("world", "base", 0.0, pose(0.0, 0.0), true)
            .unwrap();
        tree.finish();
        let e = tree.lookup("base", "tool9").unwrap_err();
        assert!(
            e.contains("no tf frame `tool9`") && e.contains("tool0"),
            "{e}"
        );
        let e = tree.lookup("base", "target").unwrap_err();
        assert!(e.contains("separate tf trees"), "{e}");
        let e = tree.lookup("world", "base").unwrap_err();
        assert!(e.contains("static"), "{e}");
    }

    #[test]
    fn a_loop_in_the_tree_is_refused() {
        let mut tree = TfTree::default();
        for (parent, child) in [("a", "b"), ("b", "c"), ("c", "a"), ("b", "tool")] {
            tree.add(parent, child, 0.0, pose(0.1, 0.0), false).unwrap();
            tree.add(parent, child, 1.0, pose(0.2, 0.0), false).unwrap();
        }
        tree.finish();
        let e = tree.lookup("a", "tool").unwrap_err();
        assert!(e.contains("form a loop"), "{e}");
    }

    #[test]
    fn stamps_beyond_another_moving_edge_are_skipped_and_counted() {
        let mut tree = TfTree::default();
        for k in 0..20 {
            let t = k as f64 * 0.01;
            tree.add("base", "a", t, pose(0.01 * k as f64, 0.0), false)
                .unwrap();
            // The second edge is published at half the rate and stops halfway.
            if k % 2 == 0 && k < 10 {
                tree.add("a", "b", t, pose(0.02 * k as f64, 0.0), false)
                    .unwrap();
            }
        }
        tree.finish();
        let (stream, skipped) = tree.lookup("base", "b").unwrap();
        assert_eq!((stream.len(), skipped), (9, 11));
        // At 0.01 the slow edge is halfway between its samples at 0 and 0.02.
        let expected = pose(0.01, 0.0) * pose(0.02, 0.0);
        assert!((stream[1].1.to_matrix() - expected.to_matrix()).abs().max() < 1e-12);
    }
}
