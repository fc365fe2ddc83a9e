//! Actor weights on the wire, and the robot's rule for swapping them in.
//!
//! Wire format: the actor's layers in order, each as its row-major `[fan_in, fan_out]` weight
//! followed by its bias, as one `[f32]` slice; [`network_layout`] (an FNV-1a hash of the layer
//! sizes) goes into [`PolicyWeights::network_layout`](shm_layout::PolicyWeights), so a robot
//! refuses weights of a network shape it does not run.
//!
//! [`WeightsGate`] is the robot's versioning state machine: it holds at most one pending
//! actor, only ever one newer than both the running and the pending one, and hands it out only
//! at an iteration boundary — so a robot never runs an older version than before and never
//! changes its policy in the middle of an iteration.

use hfc_core::maddpg::{Actor, HostLayer};

use super::TrainerError;

/// FNV-1a (32 bit) of the layer sizes: the network layout id of a weights message.
pub fn network_layout(sizes: &[usize]) -> u32 {
    let mut h: u32 = 0x811c_9dc5;
    for &s in sizes {
        for b in (s as u64).to_le_bytes() {
            h ^= b as u32;
            h = h.wrapping_mul(0x0100_0193);
        }
    }
    h
}

/// The actor's weights as one flat slice (see the module doc).
pub fn encode_actor(actor: &Actor) -> Vec<f32> {
    let mut out = Vec::new();
    for l in actor.layers() {
        out.extend_from_slice(&l.weight);
        out.extend_from_slice(&l.bias);
    }
    out
}

/// An actor of layer sizes `sizes` from a flat slice; checks the layout id, the length and
/// (through [`Actor::from_layers`]) that every weight is finite.
pub fn decode_actor(sizes: &[usize], layout: u32, flat: &[f32]) -> Result<Actor, TrainerError> {
    if layout != network_layout(sizes) {
        return Err(TrainerError::Weights(format!(
            "network layout {layout:#x}, this robot runs {:#x} (sizes {sizes:?})",
            network_layout(sizes)
        )));
    }
    let want: usize = sizes.windows(2).map(|w| w[0] * w[1] + w[1]).sum();
    if flat.len() != want {
        return Err(TrainerError::Weights(format!(
            "{} floats, sizes {sizes:?} need {want}",
            flat.len()
        )));
    }
    let mut layers = Vec::with_capacity(sizes.len().saturating_sub(1));
    let mut at = 0;
    for w in sizes.windows(2) {
        let (i, o) = (w[0], w[1]);
        let weight = flat[at..at + i * o].to_vec();
        at += i * o;
        let bias = flat[at..at + o].to_vec();
        at += o;
        layers.push(HostLayer {
            fan_in: i,
            fan_out: o,
            weight,
            bias,
        });
    }
    Actor::from_layers(layers).map_err(|e| TrainerError::Weights(e.to_string()))
}

/// A robot's weights versioning (see the module doc).
#[derive(Debug, Default)]
pub struct WeightsGate {
    running: u64,
    pending: Option<(u64, Actor)>,
    ignored: u64,
    swaps: u64,
}

impl WeightsGate {
    /// A gate whose robot runs version 0 (the policy it started with).
    pub fn new() -> Self {
        Self::default()
    }

    /// The version the robot runs.
    pub fn running(&self) -> u64 {
        self.running
    }

    /// Offers received that were not newer than what the robot runs or holds.
    pub fn ignored(&self) -> u64 {
        self.ignored
    }

    /// Versions swapped in so far.
    pub fn swaps(&self) -> u64 {
        self.swaps
    }

    /// Whether `version` would be kept (newer than the running and the pending version), so a
    /// caller can skip decoding what would be dropped.
    pub fn wants(&self, version: u64) -> bool {
        version > self.running && self.pending.as_ref().is_none_or(|(v, _)| version > *v)
    }

    /// Offers weights of `version`; kept only if [`WeightsGate::wants`] them.
    pub fn offer(&mut self, version: u64, actor: Actor) {
        if self.wants(version) {
            self.pending = Some((version, actor));
        } else {
            self.ignored += 1;
        }
    }

    /// The pending actor, if any, when `at_iteration_start`; otherwise nothing changes.
    pub fn take(&mut self, at_iteration_start: bool) -> Option<(u64, Actor)> {
        if !at_iteration_start {
            return None;
        }
        let (v, a) = self.pending.take()?;
        self.running = v;
        self.swaps += 1;
        Some((v, a))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hfc_learn::{Mlp, OutputActivation, seeded_rng};

    fn actor(seed: u64) -> Actor {
        let net = Mlp::new(
            "a",
            &[5, 4, 2],
            OutputActivation::Tanh,
            &mut seeded_rng(seed, 0),
            &candle_core::Device::Cpu,
        )
        .unwrap();
        net.to_actor().unwrap()
    }

    #[test]
    fn encode_decode_round_trips_and_refuses_other_shapes() {
        let a = actor(1);
        let sizes = a.layer_sizes();
        assert_eq!(sizes, vec![5, 4, 2]);
        let flat = encode_actor(&a);
        let b = decode_actor(&sizes, network_layout(&sizes), &flat).unwrap();
        assert_eq!(a, b);
        assert!(decode_actor(&[5, 3, 2], network_layout(&sizes), &flat).is_err());
        assert!(decode_actor(&sizes, network_layout(&sizes), &flat[1..]).is_err());
        let mut nan = flat.clone();
        nan[3] = f32::NAN;
        assert!(decode_actor(&sizes, network_layout(&sizes), &nan).is_err());
    }

    #[test]
    fn gate_swaps_only_at_iteration_start_and_never_goes_back() {
        let mut g = WeightsGate::new();
        g.offer(2, actor(2));
        assert!(g.take(false).is_none(), "never mid-iteration");
        g.offer(1, actor(1));
        assert_eq!(g.ignored(), 1, "older than pending");
        let (v, a) = g.take(true).expect("swap at the boundary");
        assert_eq!((v, a), (2, actor(2)));
        assert_eq!(g.running(), 2);
        g.offer(2, actor(3));
        g.offer(1, actor(3));
        assert!(g.take(true).is_none(), "not newer than running");
        g.offer(5, actor(5));
        g.offer(4, actor(4));
        assert_eq!(g.take(true).map(|(v, _)| v), Some(5));
        assert_eq!(g.swaps(), 2);
    }
}
