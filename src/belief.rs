//! The Bayesian belief map: one Bernoulli "holds a target" variable per
//! belief cell, in log-odds, with entropy and mutual information.

use crate::cells::CellSet;
use crate::config::SensorConfig;
use crate::geometry::Vec2;
use crate::world::World;

/// Probability of a target from log-odds.
pub fn probability(logodds: f64) -> f64 {
    1.0 / (1.0 + (-logodds).exp())
}

/// Binary entropy of a cell, bits.
pub fn entropy_bits(logodds: f64) -> f64 {
    let p = probability(logodds);
    if p <= 0.0 || p >= 1.0 {
        return 0.0;
    }
    -(p * p.log2() + (1.0 - p) * (1.0 - p).log2())
}

/// Expected information gain of one measurement of a cell with log-odds
/// `logodds` under the sensor's error model, nats (the original code's formula, docs/experiment.md; 0 at the clip).
pub fn mutual_information(logodds: f64, sensor: &SensorConfig) -> f64 {
    if logodds.abs() >= sensor.logodds_clip {
        return 0.0;
    }
    let r = logodds.exp();
    let p = r / (1.0 + r);
    let f = |rho: f64| ((r + 1.0) / (r + 1.0 / rho)).ln() - rho.ln() / (r * rho + 1.0);
    let (p_fn, p_fp) = (sensor.p_false_negative, sensor.p_false_positive);
    let p_pos = p * (1.0 - p_fn) + (1.0 - p) * p_fp;
    let p_neg = p * p_fn + (1.0 - p) * (1.0 - p_fp);
    p_pos * f(sensor.odds_occupied) + p_neg * f(sensor.odds_empty)
}

/// Log-odds of every belief cell (prior 0: p = 0.5, 1 bit).
#[derive(Debug, Clone, PartialEq)]
pub struct BeliefMap {
    logodds: Vec<f64>,
}

impl BeliefMap {
    pub fn prior(cells: usize) -> Self {
        Self {
            logodds: vec![0.0; cells],
        }
    }

    pub fn logodds(&self) -> &[f64] {
        &self.logodds
    }

    pub fn cells(&self) -> usize {
        self.logodds.len()
    }

    /// Entropy per cell, bits.
    pub fn entropy_map(&self) -> Vec<f64> {
        self.logodds.iter().map(|&l| entropy_bits(l)).collect()
    }

    /// Total entropy of the cells in `cells`, bits.
    pub fn entropy_of(&self, cells: &CellSet) -> f64 {
        cells.iter().map(|c| entropy_bits(self.logodds[c])).sum()
    }

    /// Mutual information of one measurement of each cell, nats.
    pub fn information_map(&self, sensor: &SensorConfig) -> Vec<f64> {
        self.logodds
            .iter()
            .map(|&l| mutual_information(l, sensor))
            .collect()
    }

    /// Sets one cell's log-odds: for a belief kept as evidence counts
    /// ([`crate::comms`]).
    pub fn set_logodds(&mut self, cell: usize, logodds: f64) {
        self.logodds[cell] = logodds;
    }

    /// Measures the `visible` cells: positive where a detected target lies
    /// within the association distance of the cell centre, negative elsewhere.
    pub fn update(
        &mut self,
        world: &World,
        sensor: &SensorConfig,
        visible: &CellSet,
        detected: &[&Vec2],
    ) {
        let (l_occ, l_emp) = (sensor.odds_occupied.ln(), sensor.odds_empty.ln());
        let clip = sensor.logodds_clip;
        for cell in visible.iter() {
            let hit = detects(world, sensor, cell, detected);
            let l = &mut self.logodds[cell];
            *l = (*l + if hit { l_occ } else { l_emp }).clamp(-clip, clip);
        }
    }
}

/// Whether a measurement with the `detected` targets is positive at
/// `cell`: a target lies within the association distance of its centre.
pub fn detects(world: &World, sensor: &SensorConfig, cell: usize, detected: &[&Vec2]) -> bool {
    let c = world.lattice().center(cell);
    detected
        .iter()
        .any(|t| (*t - c).norm() <= sensor.target_association_m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spec_check_values() {
        let s = SensorConfig::default();
        assert!((mutual_information(0.0, &s) - 0.1319).abs() < 5e-5);
        assert!((mutual_information(0.33f64.ln(), &s) - 0.0914).abs() < 5e-5);
        assert!((mutual_information(2.0 * 0.33f64.ln(), &s) - 0.0378).abs() < 5e-5);
        assert_eq!(mutual_information(30.0, &s), 0.0);
        assert!((entropy_bits(0.0) - 1.0).abs() < 1e-12);
        assert!((entropy_bits(4.0 * 0.33f64.ln()) - 0.092).abs() < 5e-4);
    }

    #[test]
    fn updates_follow_the_rule_and_clip() {
        let world = World::new(&crate::config::WorldConfig::default(), vec![]);
        let s = SensorConfig::default();
        let mut b = BeliefMap::prior(400);
        let visible = crate::sensing::visible_cells(&world, &s, Vec2::zeros());
        let target = Vec2::new(0.6, 0.4);
        let hit_cell = world.lattice().cell_of(Vec2::new(0.5, 0.5)).unwrap();
        for _ in 0..40 {
            b.update(&world, &s, &visible, &[&target]);
        }
        assert_eq!(b.logodds()[hit_cell], 30.0);
        let far = world.lattice().cell_of(Vec2::new(-2.5, 0.5)).unwrap();
        assert_eq!(b.logodds()[far], -30.0);
        let unseen = world.lattice().cell_of(Vec2::new(8.5, 8.5)).unwrap();
        assert_eq!(b.logodds()[unseen], 0.0);
    }
}
