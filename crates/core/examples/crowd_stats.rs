//! How crowded a robot's surroundings are in the hunt of `swarm bench sim --scale` (the
//! default hunt, capture off, 100 m² of world per hunter, seed 0, 100 iterations), per robot
//! and tick, averaged over the hunt: the bodies its range rays gather (within 3.5 m, itself
//! included), its neighbour candidates (other robots within 4 m), the bodies its slide
//! gathers (within 1.31 m, itself included) and the (ray, body) pairs of the observation's ring of rays that a
//! ray's line test keeps. These are what a robot-tick's work grows with while the world's
//! density stays fixed: the pack around the leader is denser than the world.
//!
//! `cargo run --release -p hfc-core --example crowd_stats [N …]` (default 4 16 64 256).

use hfc_core::config::Config;
use hfc_core::maddpg::ObservationSpec;
use hfc_core::sim::Hunt;

fn main() {
    let sizes: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let sizes = if sizes.is_empty() {
        vec![4, 16, 64, 256]
    } else {
        sizes
    };
    let spec = ObservationSpec::default();
    let ring: Vec<_> = (0..spec.rays).map(|k| spec.ray_direction(k)).collect();
    for n in sizes {
        let mut cfg = Config {
            hunters: n,
            ..Config::default()
        };
        cfg.world.area_per_hunter = Some(100.0);
        cfg.scale_world();
        cfg.world.max_iterations = 100;
        cfg.capture.radius = 0.001;
        cfg.capture.min_hunters = cfg.capture.min_hunters.min(n).max(1);
        let mut hunt = match Hunt::new(&cfg, 0) {
            Ok(h) => h,
            Err(e) => {
                eprintln!("{n} hunters: {e}");
                continue;
            }
        };
        let r2 = cfg.world.robot_radius * cfg.world.robot_radius + 1e-3;
        let [
            mut rays,
            mut neighbours,
            mut slide,
            mut pairs,
            mut robot_ticks,
        ] = [0u64; 5];
        while hunt.step() {
            let poses = hunt.world().poses();
            for &me in poses {
                for &b in poses {
                    let off = b - me;
                    let d2 = off.length_squared();
                    rays += u64::from(d2 <= 3.5 * 3.5);
                    neighbours += u64::from((1e-12..=16.0).contains(&d2));
                    slide += u64::from(d2 <= 1.31 * 1.31);
                    if d2 <= 3.5 * 3.5 && d2 > 1e-12 {
                        for dir in &ring {
                            let along = off.dot(*dir);
                            let kept = d2 <= r2 || (d2 - along * along <= r2 && along >= -1e-3);
                            pairs += u64::from(kept);
                        }
                    }
                }
                robot_ticks += 1;
            }
        }
        let per = |v: u64| v as f64 / robot_ticks.max(1) as f64;
        println!(
            "N {n}: ray bodies {:.1}, neighbour candidates {:.1}, slide bodies {:.1}, \
             (ray, body) pairs kept {:.1}, obstacles {}",
            per(rays),
            per(neighbours),
            per(slide),
            per(pairs),
            cfg.world.obstacle_count
        );
    }
}
