//! What the robots of a team know of each other, and the team's decisions:
//! the plan-exchange rounds, then each robot's reference in team order.
//! Under the perfect channel every robot hears everything at once; under
//! the radio ([`crate::comms`]) a robot knows of a teammate only what its
//! beacons brought, and senses teammates near it directly, for its
//! controller.

use std::sync::Arc;

use super::Episode;
use crate::clock::CallTimer;
use crate::control::Teammate;
use crate::geometry::Vec2;
use crate::recommender::{PlanMessage, TeammateView, ViewpointRecommender};

/// What a robot's recommender decided at a policy step, for its teammates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intent {
    /// The reference it asked for, world frame, m.
    pub reference: Vec2,
    /// Where it is heading beyond the reference, if it says
    /// ([`ViewpointRecommender::goal`]).
    pub goal: Option<Vec2>,
}

/// What the robots of a team have told each other so far: the intents of
/// the latest policy step and each robot's latest plan message. Kept by
/// whoever drives the episode ([`super::run_team_episode`], [`crate::env`]).
/// Under the radio these are what was sent; what each robot heard is the
/// episode's.
#[derive(Debug, Clone, Default)]
pub struct TeamTalk {
    pub last_step: Vec<Intent>,
    pub messages: Vec<Option<Arc<PlanMessage>>>,
}

impl Episode<'_> {
    /// Robot `robot`'s teammates as its recommender sees them.
    ///
    /// Under the perfect channel: each one's state, its intent of this
    /// policy step where it has decided (`this_step[j]` for the robots
    /// before it in the fixed order), else of the step before, and its
    /// latest plan message (`talk`).
    ///
    /// Under the radio: what the newest beacon it heard from each said (its
    /// state then, its latest intent, its latest plan message). A teammate
    /// never heard from is planned against at its start, where the team
    /// was deployed, with no intent.
    pub fn teammates_of(
        &self,
        robot: usize,
        this_step: &[Intent],
        talk: &TeamTalk,
    ) -> Vec<TeammateView> {
        let others = (0..self.robots.len()).filter(|&j| j != robot);
        if let Some(radio) = &self.radio {
            return others
                .map(|j| match radio.heard(robot, j) {
                    Some(beacon) => TeammateView {
                        robot: j,
                        state: beacon.state,
                        reference: beacon.intent.map(|i| i.reference),
                        goal: beacon.intent.and_then(|i| i.goal),
                        decided_this_step: beacon
                            .intent
                            .is_some_and(|i| i.period == self.policy_steps),
                        message: beacon.message.clone(),
                    },
                    None => TeammateView {
                        robot: j,
                        state: self.scene.starts[j],
                        reference: None,
                        goal: None,
                        decided_this_step: false,
                        message: None,
                    },
                })
                .collect();
        }
        others
            .map(|j| {
                let decided = this_step.get(j);
                let intent = decided.or(talk.last_step.get(j));
                TeammateView {
                    robot: j,
                    state: self.robots[j].state,
                    reference: intent.map(|i| i.reference),
                    goal: intent.and_then(|i| i.goal),
                    decided_this_step: decided.is_some(),
                    message: talk.messages.get(j).cloned().flatten(),
                }
            })
            .collect()
    }

    /// The teammates robot `robot`'s controller keeps clear of, each with
    /// the plan it is predicted by (`plans`, in team order).
    ///
    /// Under the perfect channel: every teammate, along its controller's
    /// latest plan. Under the radio: the teammates within
    /// `team.comms.sensing_range_m`, sensed directly whatever the radio
    /// does, each along its latest plan, shared over a short-range link of
    /// their own (`sensed_teammates = "plan"`), or on at its speed and
    /// heading, as a tracker would predict it (`"constant_velocity"`):
    /// `plans` holds the one or the other. The controller keeps able to
    /// stop short of each within half the gap at
    /// `mpc.teammate_braking_deceleration_mps2`, or at full braking under
    /// the radio with `brake_for_sensed`.
    pub(super) fn controller_teammates<'p>(
        &self,
        robot: usize,
        plans: &'p [Vec<Vec2>],
    ) -> Vec<Teammate<'p>> {
        let radius_m = self.config.robot.radius_m;
        let here = self.robots[robot].state.position;
        let comms = &self.config.team.comms;
        let planned = self.config.mpc.teammate_braking_deceleration_mps2;
        let (sensing, braking_mps2) = match &self.radio {
            Some(_) if comms.brake_for_sensed => {
                (comms.sensing_range_m, self.config.robot.accel_max_mps2)
            }
            Some(_) => (comms.sensing_range_m, planned),
            None => (f64::INFINITY, planned),
        };
        (0..self.robots.len())
            .filter(|&j| j != robot)
            .filter(|&j| (self.robots[j].state.position - here).norm() <= sensing)
            .map(|j| Teammate {
                position: self.robots[j].state.position,
                plan: &plans[j],
                radius_m,
                braking_mps2,
            })
            .collect()
    }

    /// Each robot's predicted positions over the controller's horizon
    /// from its sensed state: on at its speed and heading, from now
    /// (index 0) on (`sensed_teammates = "constant_velocity"`).
    pub(super) fn sensed_plans(&self) -> Vec<Vec<Vec2>> {
        let dt = self.config.robot.dt_s;
        let steps = self.config.mpc.horizon_steps;
        self.robots
            .iter()
            .map(|m| {
                let s = &m.state;
                let velocity = Vec2::new(s.heading.cos(), s.heading.sin()) * s.speed;
                (0..=steps)
                    .map(|k| s.position + velocity * (k as f64 * dt))
                    .collect()
            })
            .collect()
    }

    /// Robot `robot` decided `intent` this policy step: under the radio it
    /// sends a beacon with it.
    fn tell_intent(&mut self, robot: usize, intent: Intent) {
        let period = self.policy_steps;
        if let Some(radio) = &mut self.radio {
            radio.decided(robot, intent.reference, intent.goal, period);
        }
        self.beacon(robot);
    }

    /// Robots sent these plan messages in a round of exchange: under the
    /// radio each sends a beacon with its message, in team order.
    fn tell_messages(&mut self, messages: &[Option<Arc<PlanMessage>>]) {
        for (robot, message) in messages.iter().enumerate() {
            let (Some(radio), Some(message)) = (&mut self.radio, message) else {
                continue;
            };
            radio.wrote(robot, Arc::clone(message));
            self.beacon(robot);
        }
    }
}

/// The team's decisions of one policy step. First the rounds of plan
/// exchange (as many as the recommender that asks most wants): in each,
/// every robot that takes part plans with the messages of the round before
/// and sends a new one. Then every recommender is asked for its reference
/// in team order, each seeing what the robots before it decided (under the
/// radio: what reached it). Returns the intents and the CPU time each
/// robot's recommender spent, s.
pub fn decide(
    episode: &mut Episode<'_>,
    recommenders: &mut [&mut dyn ViewpointRecommender],
    talk: &mut TeamTalk,
) -> anyhow::Result<(Vec<Intent>, Vec<f64>)> {
    let n = recommenders.len();
    talk.messages.resize(n, None);
    let mut spent = vec![0.0; n];
    let rounds = recommenders
        .iter()
        .map(|r| r.exchange_rounds())
        .max()
        .unwrap_or(0);
    for round in 0..rounds {
        let mut sent = talk.messages.clone();
        let mut new = vec![None; n];
        for (r, recommender) in recommenders.iter_mut().enumerate() {
            if round >= recommender.exchange_rounds() {
                continue;
            }
            let teammates = episode.teammates_of(r, &[], talk);
            let started = CallTimer::start();
            let message = recommender.exchange(&episode.context_of(r, &teammates), round)?;
            spent[r] += started.elapsed_s();
            if let Some(m) = message {
                let m = Arc::new(m);
                sent[r] = Some(Arc::clone(&m));
                new[r] = Some(m);
            }
        }
        talk.messages = sent;
        episode.tell_messages(&new);
    }
    let mut this_step: Vec<Intent> = Vec::with_capacity(n);
    for (r, recommender) in recommenders.iter_mut().enumerate() {
        let teammates = episode.teammates_of(r, &this_step, talk);
        let started = CallTimer::start();
        let reference = recommender.recommend(&episode.context_of(r, &teammates))?;
        spent[r] += started.elapsed_s();
        let intent = Intent {
            reference,
            goal: recommender.goal(),
        };
        this_step.push(intent);
        episode.tell_intent(r, intent);
    }
    Ok((this_step, spent))
}
