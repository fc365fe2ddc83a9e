//! Building the map and the start positions: random from the seed, or from a TOML map file.
//!
//! A random map never covers a start position or the target, and keeps every free region
//! reachable: a draw whose free space (for a robot's body) falls into more than one connected
//! region is rejected and redrawn, up to `world.map_attempts` times. If every draw fails, the
//! first one whose only fault is small pockets (at most 1 % of the free space, out of reach)
//! gets them filled with cell-sized boxes (see `fill_pockets`).

use super::WorldError;
use super::grid::FreeGrid;
use super::map::{Map, Obstacle, ObstacleShape};
use crate::config::{Config, ScenarioKind};
use crate::seeding::SimRng;
use glam::Vec2;
use rand::Rng;
use serde::Deserialize;
use std::cmp::Reverse;
use std::path::Path;

/// The paper's Table 1: hunters H1..H4 and the target.
pub const PAPER_HUNTERS: [[f32; 2]; 4] = [
    [9.2124, 8.1487],
    [11.4781, 16.0214],
    [19.7411, 5.8412],
    [17.5324, 18.3316],
];
/// The paper's Table 1 target start.
pub const PAPER_TARGET: [f32; 2] = [14.0012, 10.9896];

/// Grid cell used for reachability checks, metres.
pub(crate) fn grid_cell(cfg: &Config) -> f32 {
    (cfg.world.robot_radius * 0.8).clamp(0.05, 0.2)
}

/// A map file: a list of `[[obstacle]]` tables.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct MapFile {
    #[serde(default)]
    obstacle: Vec<MapFileObstacle>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
enum MapFileKind {
    Disc,
    Box,
}

/// One `[[obstacle]]`: `kind = "disc"` with `radius`, or `kind = "box"` with `half_extents`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct MapFileObstacle {
    kind: MapFileKind,
    center: [f32; 2],
    radius: Option<f32>,
    half_extents: Option<[f32; 2]>,
}

/// Load obstacles from a TOML map file and check each against the world.
pub fn load_map_file(path: &Path, cfg: &Config) -> Result<Map, WorldError> {
    let text = std::fs::read_to_string(path).map_err(|e| WorldError::MapFile {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    parse_map(&text, path, cfg)
}

/// Parse a map file's text (`path` only names it in errors) and check it against the world.
pub fn parse_map(text: &str, path: &Path, cfg: &Config) -> Result<Map, WorldError> {
    let file: MapFile = toml::from_str(text).map_err(|e| WorldError::MapFile {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    let (w, h) = (cfg.world.width, cfg.world.height);
    let mut obstacles = Vec::with_capacity(file.obstacle.len());
    for (i, o) in file.obstacle.into_iter().enumerate() {
        let bad = |m: String| WorldError::MapFile {
            path: path.to_path_buf(),
            message: format!("obstacle[{i}]: {m}"),
        };
        let c = Vec2::from(o.center);
        if !c.is_finite() || c.x < 0.0 || c.y < 0.0 || c.x > w || c.y > h {
            return Err(bad(format!(
                "center {:?} is outside the {w}x{h} world",
                o.center
            )));
        }
        let shape = match (o.kind, o.radius, o.half_extents) {
            (MapFileKind::Disc, Some(radius), None) => ObstacleShape::Disc { radius },
            (MapFileKind::Box, None, Some(half_extents)) => ObstacleShape::Box { half_extents },
            (MapFileKind::Disc, _, _) => {
                return Err(bad("a disc needs `radius` (and no `half_extents`)".into()));
            }
            (MapFileKind::Box, _, _) => {
                return Err(bad("a box needs `half_extents` (and no `radius`)".into()));
            }
        };
        let ok = match shape {
            ObstacleShape::Disc { radius } => radius.is_finite() && radius > 0.0,
            ObstacleShape::Box { half_extents } => {
                half_extents.iter().all(|v| v.is_finite() && *v > 0.0)
            }
        };
        if !ok {
            return Err(bad("degenerate shape: sizes must be finite and > 0".into()));
        }
        obstacles.push(Obstacle { center: c, shape });
    }
    let map = Map::new(w, h, obstacles);
    let grid = FreeGrid::new(&map, cfg.world.robot_radius, grid_cell(cfg));
    let (_, regions) = grid.regions();
    if regions == 0 {
        return Err(WorldError::Impossible(format!(
            "map file {} leaves no free space for a robot of radius {}",
            path.display(),
            cfg.world.robot_radius
        )));
    }
    if regions > 1 {
        return Err(WorldError::Impossible(format!(
            "map file {} splits the free space into {regions} regions that cannot reach each other",
            path.display()
        )));
    }
    Ok(map)
}

/// Draw a random map that keeps every point of `keep_clear` at least its margin free.
pub fn random_map(
    cfg: &Config,
    rng: &mut SimRng,
    keep_clear: &[(Vec2, f32)],
) -> Result<Map, WorldError> {
    let w = &cfg.world;
    // The first attempt that failed only for its pockets, filled if every attempt fails.
    let mut fallback: Option<(Map, FreeGrid)> = None;
    for _ in 0..w.map_attempts {
        let mut obstacles = Vec::with_capacity(w.obstacle_count);
        let mut guard = 0;
        while obstacles.len() < w.obstacle_count && guard < 100 * (w.obstacle_count + 1) {
            guard += 1;
            let [lo, hi] = w.obstacle_size;
            let boxy = rng.random::<f32>() < w.box_fraction;
            let shape = if boxy {
                ObstacleShape::Box {
                    half_extents: [rng.random_range(lo..=hi), rng.random_range(lo..=hi)],
                }
            } else {
                ObstacleShape::Disc {
                    radius: rng.random_range(lo..=hi),
                }
            };
            let o = Obstacle {
                center: Vec2::ZERO,
                shape,
            };
            let half = o.half_size();
            let center = Vec2::new(
                rng.random_range(half.x..=(w.width - half.x)),
                rng.random_range(half.y..=(w.height - half.y)),
            );
            let o = Obstacle { center, shape };
            if keep_clear
                .iter()
                .all(|(p, m)| o.distance_to_point(*p) >= *m)
            {
                obstacles.push(o);
            }
        }
        let map = Map::new(w.width, w.height, obstacles);
        let grid = FreeGrid::new(&map, w.robot_radius, grid_cell(cfg));
        let regions = grid.regions().1;
        if regions == 1 {
            return Ok(map);
        }
        if regions > 1 && fallback.is_none() {
            fallback = Some((map, grid));
        }
    }
    if let Some(map) = fallback.and_then(|(map, grid)| fill_pockets(cfg, map, &grid, keep_clear)) {
        return Ok(map);
    }
    Err(WorldError::Impossible(format!(
        "no random map in {} attempts keeps the free space connected; lower world.obstacle_count or world.obstacle_size",
        w.map_attempts
    )))
}

/// `map` with every free cell outside its largest free region blocked by a box of the cell's
/// size, or `None` if those cells are more than 1 % of the free space or filling them leaves
/// the free space split (or crowds a point of `keep_clear`).
///
/// Why: a map counts as connected only when its free space is one region, and any pocket a
/// robot fits in but cannot reach (a cell walled in by two obstacles and a wall) splits it.
/// The more obstacles, the likelier some pocket: at 100 m² per hunter a few seeds of N = 256
/// found no map in `world.map_attempts`. A pocket matters only because a start drawn into it
/// could never leave, so filling it keeps what the check protects. It runs only after every
/// attempt failed, so the maps of every seed that found one are unchanged.
fn fill_pockets(
    cfg: &Config,
    map: Map,
    grid: &FreeGrid,
    keep_clear: &[(Vec2, f32)],
) -> Option<Map> {
    let (labels, count) = grid.regions();
    let mut sizes = vec![0usize; count as usize];
    for &l in labels.iter().filter(|l| **l != u32::MAX) {
        sizes[l as usize] += 1;
    }
    let largest = (0..count).max_by_key(|&l| (sizes[l as usize], Reverse(l)))?;
    // Pockets, not a split: what lies outside the largest region is at most 1 % of the free
    // space (a map cut in two is redrawn, never half filled in).
    let free: usize = sizes.iter().sum();
    if (free - sizes[largest as usize]) * 100 > free {
        return None;
    }
    let half = grid.cell / 2.0;
    let mut obstacles = map.obstacles.clone();
    for j in 0..grid.ny {
        for i in 0..grid.nx {
            let l = labels[j * grid.nx + i];
            if l != u32::MAX && l != largest {
                obstacles.push(Obstacle {
                    center: grid.center(i, j),
                    shape: ObstacleShape::Box {
                        half_extents: [half, half],
                    },
                });
            }
        }
    }
    if obstacles.len() > crate::config::MAX_OBSTACLES {
        return None;
    }
    let filled = Map::new(map.width, map.height, obstacles);
    let added = &filled.obstacles[map.obstacles.len()..];
    let clear = keep_clear
        .iter()
        .all(|(p, m)| added.iter().all(|o| o.distance_to_point(*p) >= *m));
    let regrid = FreeGrid::new(&filled, cfg.world.robot_radius, grid_cell(cfg));
    (clear && regrid.regions().1 == 1).then_some(filled)
}

/// Where a hunt starts.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    pub map: Map,
    pub hunters: Vec<Vec2>,
    pub target: Vec2,
}

/// Build map and start positions for `cfg` from the scenario stream and the map stream.
pub fn build_layout(
    cfg: &Config,
    map_rng: &mut SimRng,
    scenario_rng: &mut SimRng,
) -> Result<Layout, WorldError> {
    let n = cfg.hunters;
    let r = cfg.world.robot_radius;
    let clear = cfg.hfc.clearance.max(r);
    // Fixed positions first: the config's, else the paper's, else none.
    let mut hunters: Vec<Option<Vec2>> = vec![None; n];
    let mut target: Option<Vec2> = cfg.world.target_start.map(Vec2::from);
    if let Some(starts) = &cfg.world.starts {
        for (slot, s) in hunters.iter_mut().zip(starts) {
            *slot = Some(Vec2::from(*s));
        }
    } else if cfg.scenario == ScenarioKind::Paper {
        let (sx, sy) = (cfg.world.width / 20.0, cfg.world.height / 20.0);
        for (slot, p) in hunters.iter_mut().zip(PAPER_HUNTERS) {
            *slot = Some(Vec2::new(p[0] * sx, p[1] * sy));
        }
    }
    if target.is_none() && cfg.scenario == ScenarioKind::Paper {
        let (sx, sy) = (cfg.world.width / 20.0, cfg.world.height / 20.0);
        target = Some(Vec2::new(PAPER_TARGET[0] * sx, PAPER_TARGET[1] * sy));
    }
    // Table 1's H3 sits 0.26 m from the right wall: fixed starts need only the body to fit.
    let mut keep: Vec<(Vec2, f32)> = hunters.iter().flatten().map(|p| (*p, clear)).collect();
    if let Some(t) = target {
        keep.push((t, clear.max(cfg.target.radius)));
    }
    let map = match &cfg.world.map_file {
        Some(path) => load_map_file(path, cfg)?,
        None => random_map(cfg, map_rng, &keep)?,
    };
    for (i, p) in hunters.iter().enumerate() {
        if let Some(p) = p
            && !map.is_free(*p, r, 0.0)
        {
            return Err(WorldError::Impossible(format!(
                "hunter {i}'s start {:?} is inside an obstacle or too close to a wall",
                p.to_array()
            )));
        }
    }
    if let Some(t) = target
        && !map.is_free(t, cfg.target.radius, 0.0)
    {
        return Err(WorldError::Impossible(format!(
            "the target's start {:?} is inside an obstacle",
            t.to_array()
        )));
    }
    // Random positions: uniform over free space, hunters apart from each other.
    let draw = |rng: &mut SimRng, margin: f32, taken: &[Vec2]| -> Option<Vec2> {
        for _ in 0..10_000 {
            let p = Vec2::new(
                rng.random_range(0.0..cfg.world.width),
                rng.random_range(0.0..cfg.world.height),
            );
            if map.is_free(p, margin, 0.0)
                && taken.iter().all(|q| (p - *q).length() >= 2.0 * r + 0.1)
            {
                return Some(p);
            }
        }
        None
    };
    let fixed_target = target;
    for _attempt in 0..100 {
        let target_pos = match fixed_target {
            Some(t) => t,
            None => draw(scenario_rng, clear.max(cfg.target.radius), &[])
                .ok_or_else(|| WorldError::Impossible("no free position for the target".into()))?,
        };
        let mut placed: Vec<Vec2> = hunters.iter().flatten().copied().collect();
        let mut out = Vec::with_capacity(n);
        for slot in &hunters {
            match slot {
                Some(p) => out.push(*p),
                None => {
                    let p = draw(scenario_rng, clear, &placed).ok_or_else(|| {
                        WorldError::Impossible(format!("no free start position for {n} hunters"))
                    })?;
                    placed.push(p);
                    out.push(p);
                }
            }
        }
        let all_fixed = hunters.iter().all(Option::is_some) && fixed_target.is_some();
        if all_fixed || !super::capture::is_captured(target_pos, &out, &cfg.capture) {
            return Ok(Layout {
                map,
                hunters: out,
                target: target_pos,
            });
        }
    }
    Err(WorldError::Impossible(
        "every drawn start is already a capture; widen the world or shrink capture.radius".into(),
    ))
}

/// Start positions of targets 1.. of a hunt of `target.count` (none for one target), drawn
/// from their own stream after the layout is built, so that a one-target hunt is unchanged:
/// uniform over free space, each clear of obstacles like the first target, and none already
/// captured by the hunters' starts.
pub fn other_targets(
    cfg: &Config,
    layout: &Layout,
    rng: &mut SimRng,
) -> Result<Vec<Vec2>, WorldError> {
    let margin = cfg
        .hfc
        .clearance
        .max(cfg.world.robot_radius)
        .max(cfg.target.radius);
    let mut out = Vec::new();
    for k in 1..cfg.target.count {
        let found = (0..10_000).find_map(|_| {
            let p = Vec2::new(
                rng.random_range(0.0..cfg.world.width),
                rng.random_range(0.0..cfg.world.height),
            );
            (layout.map.is_free(p, margin, 0.0)
                && !super::capture::is_captured(p, &layout.hunters, &cfg.capture))
            .then_some(p)
        });
        out.push(found.ok_or_else(|| {
            WorldError::Impossible(format!("no free start position for target {k}"))
        })?);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 256 hunters at 100 m² each, the obstacle count grown with the area.
    fn crowded(map_attempts: u32) -> Config {
        let mut cfg = Config {
            hunters: 256,
            ..Config::default()
        };
        cfg.world.area_per_hunter = Some(100.0);
        cfg.world.map_attempts = map_attempts;
        cfg.scale_world();
        cfg.validate().expect("valid");
        cfg
    }

    #[test]
    fn a_map_split_only_by_pockets_has_them_filled() {
        // Seed 1's first draws all leave some unreachable pocket (with 200 attempts too).
        let cfg = crowded(2);
        let mut rng = crate::seeding::owner_rng(1, crate::seeding::Owner::Map);
        let map = random_map(&cfg, &mut rng, &[]).expect("a map once its pockets are filled");
        let grid = FreeGrid::new(&map, cfg.world.robot_radius, grid_cell(&cfg));
        assert_eq!(grid.regions().1, 1);
        let cell = grid_cell(&cfg);
        let fills = map
            .obstacles
            .iter()
            .filter(|o| {
                matches!(o.shape, ObstacleShape::Box { half_extents } if half_extents == [cell / 2.0; 2])
            })
            .count();
        assert!(fills > 0 && map.obstacles.len() - fills <= cfg.world.obstacle_count);
        // The hunt on it starts and steps.
        let mut hunt = crate::sim::Hunt::new(&cfg, 1).expect("hunt");
        assert!(hunt.step());
    }
}
