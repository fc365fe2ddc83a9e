//! The world with several targets: each is captured by the single-target rule, a captured one
//! stops and is no longer sensed, the hunt ends when all are captured, snapshots carry every
//! target, and one target is the single-target world exactly.

use super::*;
use crate::sim::Hunt;

fn several(k: u32, hunters: usize) -> Config {
    let mut cfg = Config {
        hunters,
        ..Config::default()
    };
    cfg.target.count = k;
    cfg.validate().expect("valid");
    cfg
}

#[test]
fn one_target_draws_what_the_single_target_world_drew() {
    // `target.count = 1` is the default: the hunt of a config that never names it.
    let cfg = Config::default();
    let a = Hunt::new(&cfg, 7).unwrap();
    assert_eq!(a.world().target_positions().len(), 1);
    let s = a.run();
    assert!(s.captures.is_empty(), "{s:?}");
    assert!(
        !serde_json::to_string(&s).unwrap().contains("captures"),
        "the JSON of a one-target hunt is unchanged"
    );
}

#[test]
fn every_target_is_captured_before_the_hunt_ends() {
    let cfg = several(2, 8);
    let mut ended_captured = 0;
    for seed in 0..6 {
        let mut hunt = Hunt::new(&cfg, seed).unwrap();
        let starts = hunt.world().target_positions();
        assert_eq!(starts.len(), 2);
        assert_ne!(starts[0], starts[1]);
        let mut seen_one_captured = false;
        while hunt.step() {
            let caught = hunt.world().targets_captured();
            if caught.iter().any(|c| *c) {
                seen_one_captured = true;
            }
            assert!(
                !caught.iter().all(|c| *c),
                "all captured but the hunt goes on"
            );
        }
        let s = hunt.world().summary();
        assert_eq!(s.captures.len(), 2, "{s:?}");
        if s.captured {
            ended_captured += 1;
            assert!(seen_one_captured || s.captures[0] == s.captures[1]);
            let last = s.captures.iter().map(|c| c.expect("captured")).max();
            assert_eq!(s.capture_iteration, last, "{s:?}");
        } else {
            assert!(s.captures.iter().any(Option::is_none), "{s:?}");
        }
    }
    assert!(
        ended_captured > 0,
        "no hunt of 8 against 2 ended in capture"
    );
}

#[test]
fn a_captured_target_stops_and_robots_sense_the_nearest_free_one() {
    let cfg = several(2, 8);
    for seed in 0..10 {
        let mut hunt = Hunt::new(&cfg, seed).unwrap();
        while hunt.step() {
            let w = hunt.world();
            let caught = w.targets_captured();
            let Some(k) = caught.iter().position(|c| *c) else {
                continue;
            };
            if caught.iter().all(|c| *c) {
                break;
            }
            let free = 1 - k;
            let at = w.target_positions()[k];
            // Noise is off by default: fitness is minus the distance to the free target.
            let tick = w.observe();
            for s in &tick.slots {
                let want = -(s.pose - w.target_positions()[free]).length();
                assert!((s.fitness - want).abs() < 1e-4, "{} vs {want}", s.fitness);
            }
            for _ in 0..25 {
                if !hunt.step() {
                    break;
                }
                assert_eq!(
                    hunt.world().target_positions()[k],
                    at,
                    "captured target moved"
                );
            }
            return;
        }
    }
    panic!("no seed of 0..10 had one target captured before the other");
}

#[test]
fn a_snapshot_of_several_targets_resumes_the_same_hunt() {
    let cfg = several(3, 8);
    let mut hunt = Hunt::new(&cfg, 11).unwrap();
    for _ in 0..37 {
        hunt.step();
    }
    let snap = hunt.world().snapshot();
    assert_eq!(snap.other_targets.len(), 2);
    let restored = World::restore(&cfg, 11, &snap).unwrap();
    assert_eq!(restored.snapshot(), snap);
    assert_eq!(restored.target_positions(), hunt.world().target_positions());
    let one = several(1, 8);
    assert!(matches!(
        World::restore(&one, 11, &snap),
        Err(WorldError::Impossible(m)) if m.contains("3 targets")
    ));
}

#[test]
fn target_count_outside_its_range_is_refused() {
    for k in [0, 17] {
        let mut cfg = Config::default();
        cfg.target.count = k;
        let e = cfg.validate().unwrap_err().to_string();
        assert!(e.contains("target.count"), "{e}");
    }
}
