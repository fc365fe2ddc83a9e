//! Property tests of the in-process hunt: physics never lets bodies overlap, roles are always
//! one leader plus the configured antagonists, corrected desired positions are accessible,
//! and the target never leaves the world.

use glam::Vec2;
use hfc_core::config::{Config, PlannerKind, StrategyKind};
use hfc_core::hfc::{Role, assign_roles, correct_desired_position};
use hfc_core::seeding::{Owner, owner_rng};
use hfc_core::sim::Hunt;
use hfc_core::world::map::{Map, Obstacle, ObstacleShape};
use hfc_core::world::mapgen::random_map;
use proptest::prelude::*;

fn config(
    planner: PlannerKind,
    strategy: StrategyKind,
    hunters: usize,
    obstacles: usize,
) -> Config {
    let mut cfg = Config {
        planner,
        strategy,
        hunters,
        ..Config::default()
    };
    cfg.capture.min_hunters = cfg.capture.min_hunters.min(hunters);
    cfg.world.obstacle_count = obstacles;
    cfg.world.max_iterations = 40;
    cfg
}

fn planner() -> impl Strategy<Value = PlannerKind> {
    prop_oneof![Just(PlannerKind::Straight), Just(PlannerKind::Apf)]
}

fn strategy() -> impl Strategy<Value = StrategyKind> {
    prop::sample::select(StrategyKind::ALL.to_vec())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// No robot ever ends a tick inside an obstacle, a wall or another robot; the target never
    /// leaves the world or enters an obstacle.
    #[test]
    fn no_tick_ends_in_penetration(seed in 0u64..1_000_000, p in planner(), s in strategy(),
                                   hunters in 2usize..9, obstacles in 0usize..25) {
        let cfg = config(p, s, hunters, obstacles);
        let mut hunt = Hunt::new(&cfg, seed).expect("valid world");
        let r = cfg.world.robot_radius;
        loop {
            let world = hunt.world();
            let map = world.map();
            let poses = world.poses();
            for (i, a) in poses.iter().enumerate() {
                prop_assert!(map.is_free(*a, r, 0.0), "robot {i} at {a:?} penetrates the map");
                for b in &poses[i + 1..] {
                    prop_assert!((*a - *b).length() >= 2.0 * r, "robots overlap: {a:?} {b:?}");
                }
            }
            let t = world.target_position();
            prop_assert!(t.x >= 0.0 && t.y >= 0.0 && t.x <= map.width && t.y <= map.height);
            prop_assert!(map.is_free(t, cfg.target.radius, 0.0), "target in an obstacle at {t:?}");
            if !hunt.step() {
                break;
            }
        }
    }

    /// Every robot's role at every iteration: exactly one leader and the configured number of
    /// antagonists, the same roles seen by all robots.
    #[test]
    fn roles_are_one_leader_plus_antagonists(fitness in prop::collection::vec(-30.0f32..0.0, 1..65),
                                             lambda in 1.0f32..4.0) {
        let n = fitness.len();
        let mut cfg = Config {
            hunters: n,
            ..Config::default()
        };
        cfg.hfc.lambda = lambda;
        let na = cfg.antagonist_count(n);
        let roles = assign_roles(&fitness, &vec![true; n], na);
        prop_assert_eq!(roles.iter().filter(|r| **r == Role::Leader).count(), 1);
        prop_assert_eq!(roles.iter().filter(|r| **r == Role::Antagonist).count(), na);
        let lo = (n as f32 - 1.0) / (cfg.hfc.lambda + 1.0);
        let hi = (n as f32 - 1.0) / cfg.hfc.lambda;
        if n > 1 && lo.ceil() <= hi.floor() {
            prop_assert!(na as f32 >= lo - 1e-4 && na as f32 <= hi + 1e-4, "N_A {na} outside [{lo}, {hi}]");
        }
    }

    /// Dp correction always returns an accessible point, on random maps and anywhere.
    #[test]
    fn corrected_dp_is_accessible(seed in 0u64..100_000, x in -5.0f32..25.0, y in -5.0f32..25.0,
                                  obstacles in 0usize..30) {
        let mut cfg = Config::default();
        cfg.world.obstacle_count = obstacles;
        let mut rng = owner_rng(seed, Owner::Map);
        let map = random_map(&cfg, &mut rng, &[]).expect("map");
        let c = cfg.hfc.clearance;
        let p = correct_desired_position(&map, Vec2::new(x, y), c);
        prop_assert!(map.is_accessible(p, c), "{p:?} not accessible (from {x}, {y})");
        if map.is_accessible(Vec2::new(x, y), c) {
            prop_assert_eq!(p, Vec2::new(x, y));
        }
    }
}

/// Touching obstacles (a pocket between a disc and a box) still correct to a free point.
#[test]
fn correction_escapes_overlapping_obstacles() {
    let map = Map::new(
        20.0,
        20.0,
        vec![
            Obstacle {
                center: Vec2::new(10.0, 10.0),
                shape: ObstacleShape::Disc { radius: 2.0 },
            },
            Obstacle {
                center: Vec2::new(12.0, 10.0),
                shape: ObstacleShape::Box {
                    half_extents: [1.5, 1.5],
                },
            },
        ],
    );
    for p in [
        Vec2::new(11.0, 10.0),
        Vec2::new(10.0, 10.0),
        Vec2::new(12.0, 10.0),
    ] {
        let q = correct_desired_position(&map, p, 0.3);
        assert!(map.is_accessible(q, 0.3), "{p:?} -> {q:?}");
    }
}
