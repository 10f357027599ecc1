//! A belief kept as evidence: per cell, how many measurements saw it with
//! and without a target. Merging two robots' knowledge is then adding the
//! measurements one lacks, each once, and the result does not depend on
//! the order in which they arrived.

use crate::belief::{self, BeliefMap};
use crate::cells::CellSet;
use crate::config::SensorConfig;
use crate::geometry::Vec2;
use crate::world::World;

/// One robot's measurement at one policy step.
#[derive(Debug, Clone, PartialEq)]
pub struct Measurement {
    /// The belief cells it saw.
    pub visible: CellSet,
    /// Those of `visible` where it detected a target.
    pub hits: CellSet,
}

impl Measurement {
    /// What a robot measures with the `visible` cells and the `detected`
    /// targets, by the belief's rule ([`belief::detects`]).
    pub fn new(world: &World, sensor: &SensorConfig, visible: CellSet, detected: &[&Vec2]) -> Self {
        let mut hits = CellSet::EMPTY;
        for cell in visible.iter() {
            if belief::detects(world, sensor, cell, detected) {
                hits.insert(cell);
            }
        }
        Self { visible, hits }
    }
}

/// A belief as evidence counts. A cell's log-odds is its positive
/// measurements times ln(odds_occupied) plus its negative ones times
/// ln(odds_empty), clipped once at ±`logodds_clip`. (The shared belief of
/// the perfect channel clips after every measurement instead; the two
/// agree until a cell's evidence reaches the clip and turns.)
#[derive(Debug, Clone, PartialEq)]
pub struct EvidenceMap {
    positive: Vec<u32>,
    negative: Vec<u32>,
    belief: BeliefMap,
}

impl EvidenceMap {
    /// No evidence: the prior over `cells` cells.
    pub fn prior(cells: usize) -> Self {
        Self {
            positive: vec![0; cells],
            negative: vec![0; cells],
            belief: BeliefMap::prior(cells),
        }
    }

    /// Adds one measurement.
    pub fn add(&mut self, sensor: &SensorConfig, m: &Measurement) {
        let (l_occ, l_emp) = (sensor.odds_occupied.ln(), sensor.odds_empty.ln());
        let clip = sensor.logodds_clip;
        for cell in m.visible.iter() {
            if m.hits.contains(cell) {
                self.positive[cell] += 1;
            } else {
                self.negative[cell] += 1;
            }
            let l = self.positive[cell] as f64 * l_occ + self.negative[cell] as f64 * l_emp;
            self.belief.set_logodds(cell, l.clamp(-clip, clip));
        }
    }

    /// The belief the evidence makes.
    pub fn belief(&self) -> &BeliefMap {
        &self.belief
    }

    /// Measurements of `cell` so far, positive and negative.
    pub fn counts(&self, cell: usize) -> (u32, u32) {
        (self.positive[cell], self.negative[cell])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::WorldConfig;

    #[test]
    fn evidence_adds_up_in_any_order_and_clips_once() {
        let world = World::new(&WorldConfig::default(), vec![]);
        let s = SensorConfig::default();
        let target = Vec2::new(0.6, 0.4);
        let near = Measurement::new(
            &world,
            &s,
            crate::sensing::visible_cells(&world, &s, Vec2::zeros()),
            &[&target],
        );
        let far = Measurement::new(
            &world,
            &s,
            crate::sensing::visible_cells(&world, &s, Vec2::new(2.0, 0.0)),
            &[],
        );
        let hit = world.lattice().cell_of(target).unwrap();
        assert!(near.hits.contains(hit) && !far.hits.contains(hit));
        let (mut a, mut b) = (EvidenceMap::prior(400), EvidenceMap::prior(400));
        for m in [&near, &far, &near] {
            a.add(&s, m);
        }
        for m in [&far, &near, &near] {
            b.add(&s, m);
        }
        assert_eq!(a, b, "the order of the measurements does not matter");
        assert_eq!(a.counts(hit), (2, 1));
        let l = 2.0 * s.odds_occupied.ln() + s.odds_empty.ln();
        assert!((a.belief().logodds()[hit] - l).abs() < 1e-12);
        let mut saturated = EvidenceMap::prior(400);
        for _ in 0..100 {
            saturated.add(&s, &far);
        }
        let cell = far.visible.iter().find(|&c| c != hit).unwrap();
        assert_eq!(saturated.belief().logodds()[cell], -s.logodds_clip);
    }
}
