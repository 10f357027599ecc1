//! The radio between a team's robots (`[team.comms] model = "radio"`):
//! who hears whom, with what delay and loss, and what each robot knows.
//!
//! Each robot keeps its own belief, as evidence counts
//! ([`EvidenceMap`]), made of its own measurements and of those it has
//! heard of. The episode keeps every measurement once, in a log per robot,
//! so a robot's knowledge is a count per teammate: how many of that
//! teammate's measurements it holds (a vector clock). A robot sends a
//! *beacon* with everything it knows now: its state, that clock, its
//! latest intent and plan message. A receiver adds the measurements its
//! own clock lacks, each exactly once, and keeps the sender's latest
//! beacon as what it knows of that teammate. Measurements a beacon carries
//! are those the sender holds, its own and those it heard, so knowledge
//! also travels from robot to robot over time (store and forward).
//!
//! A beacon goes out on every link that stands when it is sent: within
//! `range_m` and, with `line_of_sight`, not cut by an obstacle or a wall.
//! Each link loses it with probability `loss`, drawn per beacon and link
//! from the episode's channel stream. With `relay`, receivers pass it on
//! at once over their own links (each hop drawn again), so a chain of
//! robots shares within the period. It arrives `latency_periods` decision
//! periods after it was sent (0: at once).

mod evidence;

pub use evidence::{EvidenceMap, Measurement};

use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::belief::{mutual_information, BeliefMap};
use crate::cells::CellSet;
use crate::config::{CommsConfig, SensorConfig};
use crate::geometry::Vec2;
use crate::recommender::PlanMessage;
use crate::robot::RobotState;
use crate::world::World;

/// A decision a robot told its teammates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeardIntent {
    /// The reference it chose, world frame, m.
    pub reference: Vec2,
    /// Where it is heading beyond it, if it said, world frame, m.
    pub goal: Option<Vec2>,
    /// The decision period it chose it in.
    pub period: usize,
}

/// What a robot sends: everything it knows when it sends it.
#[derive(Debug, Clone)]
pub struct Beacon {
    /// Who sent it.
    pub from: usize,
    /// Order of sending within the episode: a larger one is newer.
    seq: u64,
    /// Its state when it sent it.
    pub state: RobotState,
    /// How many of each robot's measurements it held.
    knows: Vec<usize>,
    /// Its latest decision.
    pub intent: Option<HeardIntent>,
    /// Its latest plan message.
    pub message: Option<Arc<PlanMessage>>,
}

/// What one robot knows.
#[derive(Debug, Clone)]
struct Knowledge {
    evidence: EvidenceMap,
    /// Mutual information of measuring each cell on `evidence`, nats.
    information: Vec<f64>,
    /// Whether `information` is behind `evidence`.
    stale: bool,
    /// How many of each robot's measurements `evidence` holds.
    knows: Vec<usize>,
    /// The cells the measurements it holds saw.
    seen: CellSet,
    /// Per teammate, the newest beacon heard from it.
    heard: Vec<Option<Beacon>>,
    /// Its own latest decision and plan message, for its beacons.
    intent: Option<HeardIntent>,
    message: Option<Arc<PlanMessage>>,
}

/// The channel and the team's knowledge, for one episode.
#[derive(Debug, Clone)]
pub struct Radio {
    cfg: CommsConfig,
    rng: ChaCha8Rng,
    /// Every measurement of the episode, per robot, in order.
    log: Vec<Vec<Measurement>>,
    /// What the team knows together: every measurement.
    team: EvidenceMap,
    robots: Vec<Knowledge>,
    /// Beacons on their way: (period due, receiver, beacon), in sending order.
    in_flight: Vec<(usize, usize, Beacon)>,
    next_seq: u64,
    /// Beacons sent to a receiver over a standing link, and those lost.
    sent: u64,
    lost: u64,
}

impl Radio {
    /// A team of `robots` that knows nothing yet; `seed` seeds the losses.
    pub fn new(cfg: &CommsConfig, cells: usize, robots: usize, seed: u64) -> Self {
        let knowledge = Knowledge {
            evidence: EvidenceMap::prior(cells),
            information: Vec::new(),
            stale: true,
            knows: vec![0; robots],
            seen: CellSet::EMPTY,
            heard: vec![None; robots],
            intent: None,
            message: None,
        };
        Self {
            cfg: cfg.clone(),
            rng: ChaCha8Rng::seed_from_u64(seed),
            log: vec![Vec::new(); robots],
            team: EvidenceMap::prior(cells),
            robots: vec![knowledge; robots],
            in_flight: Vec::new(),
            next_seq: 0,
            sent: 0,
            lost: 0,
        }
    }

    /// Each robot's measurement of this period (`measurements[r]` is robot
    /// r's), kept by the robot that made it and added to what the team
    /// knows. Returns the information the team gained, nats: the chain
    /// rule over the robots in team order, each measurement's mutual
    /// information on the team's belief after those before it.
    pub fn measure(&mut self, sensor: &SensorConfig, measurements: Vec<Measurement>) -> f64 {
        let mut gained = 0.0;
        for (r, m) in measurements.into_iter().enumerate() {
            let team = self.team.belief().logodds();
            gained += m
                .visible
                .iter()
                .map(|c| mutual_information(team[c], sensor))
                .sum::<f64>();
            self.team.add(sensor, &m);
            let own = &mut self.robots[r];
            own.evidence.add(sensor, &m);
            own.seen.union_with(&m.visible);
            own.knows[r] += 1;
            own.stale = true;
            self.log[r].push(m);
        }
        gained
    }

    /// Records robot `robot`'s decision of `period`, for its next beacons.
    pub fn decided(&mut self, robot: usize, reference: Vec2, goal: Option<Vec2>, period: usize) {
        self.robots[robot].intent = Some(HeardIntent {
            reference,
            goal,
            period,
        });
    }

    /// Records robot `robot`'s latest plan message, for its next beacons.
    pub fn wrote(&mut self, robot: usize, message: Arc<PlanMessage>) {
        self.robots[robot].message = Some(message);
    }

    /// Robot `from` sends a beacon in `period` from the robots' `states`:
    /// over the links that stand, each link losing it with the channel's
    /// probability, relayed if the channel relays; it arrives at once or
    /// joins the beacons in flight.
    pub fn broadcast(
        &mut self,
        world: &World,
        sensor: &SensorConfig,
        states: &[RobotState],
        from: usize,
        period: usize,
    ) {
        let own = &self.robots[from];
        let beacon = Beacon {
            from,
            seq: self.next_seq,
            state: states[from],
            knows: own.knows.clone(),
            intent: own.intent,
            message: own.message.clone(),
        };
        self.next_seq += 1;
        let n = states.len();
        let mut reached = vec![false; n];
        reached[from] = true;
        let mut senders = vec![from];
        while let Some(u) = senders.pop() {
            for v in 0..n {
                if reached[v] || !self.link(world, states[u].position, states[v].position) {
                    continue;
                }
                self.sent += 1;
                if self.cfg.loss > 0.0 && self.rng.random_bool(self.cfg.loss) {
                    self.lost += 1;
                    continue;
                }
                reached[v] = true;
                if self.cfg.relay {
                    senders.push(v);
                }
            }
        }
        for (to, _) in reached
            .iter()
            .enumerate()
            .filter(|&(to, &r)| r && to != from)
        {
            if self.cfg.latency_periods == 0 {
                self.receive(sensor, to, &beacon);
            } else {
                let due = period + self.cfg.latency_periods;
                self.in_flight.push((due, to, beacon.clone()));
            }
        }
    }

    /// Delivers the beacons due by `period`, in the order they were sent.
    pub fn deliver_due(&mut self, sensor: &SensorConfig, period: usize) {
        let (due, later): (Vec<_>, Vec<_>) = std::mem::take(&mut self.in_flight)
            .into_iter()
            .partition(|(at, _, _)| *at <= period);
        self.in_flight = later;
        for (_, to, beacon) in due {
            self.receive(sensor, to, &beacon);
        }
    }

    /// Whether two robots at `a` and `b` hear each other.
    fn link(&self, world: &World, a: Vec2, b: Vec2) -> bool {
        (a - b).norm() <= self.cfg.range_m && (!self.cfg.line_of_sight || world.line_of_sight(a, b))
    }

    /// Robot `to` takes in a beacon: the measurements it lacks, each once,
    /// and the sender's news if it is newer than what it heard before.
    fn receive(&mut self, sensor: &SensorConfig, to: usize, beacon: &Beacon) {
        let own = &mut self.robots[to];
        for (origin, &held) in beacon.knows.iter().enumerate() {
            for m in self.log[origin].iter().take(held).skip(own.knows[origin]) {
                own.evidence.add(sensor, m);
                own.seen.union_with(&m.visible);
                own.stale = true;
            }
            own.knows[origin] = own.knows[origin].max(held);
        }
        let newer = own.heard[beacon.from]
            .as_ref()
            .is_none_or(|b| b.seq < beacon.seq);
        if newer {
            own.heard[beacon.from] = Some(beacon.clone());
        }
    }

    /// Brings every robot's information map up to its evidence.
    pub fn refresh(&mut self, sensor: &SensorConfig) {
        for own in self.robots.iter_mut().filter(|k| k.stale) {
            own.information = own.evidence.belief().information_map(sensor);
            own.stale = false;
        }
    }

    /// Robot `robot`'s belief.
    pub fn belief_of(&self, robot: usize) -> &BeliefMap {
        self.robots[robot].evidence.belief()
    }

    /// Robot `robot`'s evidence.
    pub fn evidence_of(&self, robot: usize) -> &EvidenceMap {
        &self.robots[robot].evidence
    }

    /// Mutual information of measuring each cell on robot `robot`'s belief,
    /// nats, as of the latest [`refresh`](Self::refresh).
    pub fn information_of(&self, robot: usize) -> &[f64] {
        &self.robots[robot].information
    }

    /// The cells the measurements robot `robot` holds saw.
    pub fn seen_by(&self, robot: usize) -> &CellSet {
        &self.robots[robot].seen
    }

    /// What the team knows together.
    pub fn team_belief(&self) -> &BeliefMap {
        self.team.belief()
    }

    /// Every measurement of the team, each once.
    pub fn team_evidence(&self) -> &EvidenceMap {
        &self.team
    }

    /// How many of each robot's measurements robot `robot` holds, in team order.
    pub fn knows(&self, robot: usize) -> &[usize] {
        &self.robots[robot].knows
    }

    /// Robot `robot`'s measurements so far, in order.
    pub fn measurements_of(&self, robot: usize) -> &[Measurement] {
        &self.log[robot]
    }

    /// The newest beacon robot `robot` heard from `teammate`, if any.
    pub fn heard(&self, robot: usize, teammate: usize) -> Option<&Beacon> {
        self.robots[robot].heard[teammate].as_ref()
    }

    /// Beacons sent over standing links, and the share of them lost.
    pub fn losses(&self) -> (u64, f64) {
        let share = if self.sent == 0 {
            0.0
        } else {
            self.lost as f64 / self.sent as f64
        };
        (self.sent, share)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{CommsModel, WorldConfig};

    fn at(x: f64) -> RobotState {
        RobotState::at_rest(Vec2::new(x, 0.0), 0.0)
    }

    fn radio(range_m: f64, relay: bool, latency_periods: usize) -> Radio {
        let cfg = CommsConfig {
            model: CommsModel::Radio,
            range_m,
            relay,
            latency_periods,
            ..CommsConfig::default()
        };
        Radio::new(&cfg, 400, 3, 7)
    }

    fn measurement(world: &World, s: &SensorConfig, x: f64) -> Measurement {
        let visible = crate::sensing::visible_cells(world, s, Vec2::new(x, 0.0));
        Measurement::new(world, s, visible, &[])
    }

    #[test]
    fn relay_carries_a_chain_and_range_cuts_it() {
        let world = World::new(&WorldConfig::default(), vec![]);
        let s = SensorConfig::default();
        let states = [at(-6.0), at(0.0), at(6.0)];
        for (relay, far_hears) in [(false, false), (true, true)] {
            let mut r = radio(7.0, relay, 0);
            let ms = states
                .iter()
                .map(|st| measurement(&world, &s, st.position.x))
                .collect();
            r.measure(&s, ms);
            r.broadcast(&world, &s, &states, 0, 0);
            assert!(r.heard(1, 0).is_some(), "the neighbour hears");
            assert_eq!(r.heard(2, 0).is_some(), far_hears, "relay {relay}");
            let only_0 = world.lattice().cell_of(Vec2::new(-6.5, 0.5)).unwrap();
            assert_eq!(r.seen_by(2).contains(only_0), far_hears, "relay {relay}");
        }
    }

    #[test]
    fn latency_holds_a_beacon_for_its_periods() {
        let world = World::new(&WorldConfig::default(), vec![]);
        let s = SensorConfig::default();
        let states = [at(-1.0), at(1.0), at(3.0)];
        let mut r = radio(f64::INFINITY, false, 2);
        r.broadcast(&world, &s, &states, 0, 5);
        r.deliver_due(&s, 6);
        assert!(r.heard(1, 0).is_none());
        r.deliver_due(&s, 7);
        assert!(r.heard(1, 0).is_some() && r.heard(2, 0).is_some());
    }
}
