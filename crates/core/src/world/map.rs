//! The static map: a W×H rectangle with disc and box obstacles (parry2d shapes).
//!
//! Every geometric question the simulation asks of the map is answered here: is a disc of a
//! given radius free at a point, where does a moving disc first touch something, where is the
//! closest accessible point, what does a range sensor read. Obstacles are immutable once the
//! map is built; walls (the world's edges) behave like obstacles.
//!
//! Invariant: a position accepted by [`Map::sweep_disc`] keeps at least [`CONTACT_GAP`] between
//! the disc and every obstacle, wall and listed robot, so no body ever penetrates another.
//!
//! Cost: each question looks only at the obstacles and robots near where it is asked (the
//! obstacles through [`ObstacleGrid`], built on first use; the robots by a distance check), so
//! its cost follows the density of the world, not the number of robots or obstacles — and its
//! answer is bit for bit what testing every obstacle and robot gives.

use std::sync::OnceLock;

use super::obstacle_index::ObstacleGrid;

use glam::Vec2;
use parry2d::math::Pose;
use parry2d::query::{self, PointQuery, Ray, RayCast, ShapeCastOptions};
use parry2d::shape::{Ball, Cuboid};
use serde::{Deserialize, Serialize};

/// The gap a move keeps to whatever it stops against, in metres.
pub const CONTACT_GAP: f32 = 1e-4;
/// How far before the exact contact a stopped move ends, in metres.
const CONTACT_SKIN: f32 = 1e-3;
/// How far beyond an obstacle's bounding box, inflated by a disc's radius, [`Map::free_cells`]
/// still tests cells, metres: far more than f32 rounding of a distance in a 1000 m world
/// (a few ulps of 1000, about 10⁻⁴), so every cell it leaves out passes the test.
pub const FAR_CELL: f32 = 0.1;

/// The shape of a static obstacle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum ObstacleShape {
    /// A disc of the given radius.
    Disc { radius: f32 },
    /// An axis-aligned box with the given half extents.
    Box { half_extents: [f32; 2] },
}

/// A static obstacle: a shape at a position.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Obstacle {
    pub center: Vec2,
    pub shape: ObstacleShape,
}

/// What a moving body first touched.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Contact {
    /// A static obstacle or a wall.
    Obstacle,
    /// Another robot.
    Robot,
}

/// The end of a swept move.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sweep {
    /// Where the disc ends (the full move, or just short of the first contact).
    pub end: Vec2,
    /// What the full move would have touched first, if anything.
    pub contact: Option<Contact>,
    /// Outward surface normal at the contact (zero when there was none).
    pub normal: Vec2,
}

impl Obstacle {
    fn pose(&self) -> Pose {
        Pose::from_translation(self.center)
    }

    /// Half extents of the obstacle's bounding box.
    pub fn half_size(&self) -> Vec2 {
        match self.shape {
            ObstacleShape::Disc { radius } => Vec2::splat(radius),
            ObstacleShape::Box { half_extents } => Vec2::from(half_extents),
        }
    }

    /// Distance from `p` to the obstacle's surface; 0 when `p` is inside.
    pub fn distance_to_point(&self, p: Vec2) -> f32 {
        match self.shape {
            ObstacleShape::Disc { radius } => {
                Ball::new(radius).distance_to_point(&self.pose(), p, true)
            }
            ObstacleShape::Box { half_extents } => {
                Cuboid::new(Vec2::from(half_extents)).distance_to_point(&self.pose(), p, true)
            }
        }
    }

    /// The closest boundary point to `p` and whether `p` was inside (parry2d projection).
    pub fn project(&self, p: Vec2) -> (Vec2, bool) {
        let proj = match self.shape {
            ObstacleShape::Disc { radius } => {
                Ball::new(radius).project_point(&self.pose(), p, false)
            }
            ObstacleShape::Box { half_extents } => {
                Cuboid::new(Vec2::from(half_extents)).project_point(&self.pose(), p, false)
            }
        };
        (proj.point, proj.is_inside)
    }

    /// Outward normal of the surface nearest to `p`.
    pub fn outward_normal(&self, p: Vec2) -> Vec2 {
        let (q, inside) = self.project(p);
        let d = if inside { q - p } else { p - q };
        let n = d.normalize_or_zero();
        if n != Vec2::ZERO {
            return n;
        }
        // `p` on the surface exactly, or at a disc's centre: use the direction from the centre.
        let c = (p - self.center).normalize_or_zero();
        if c != Vec2::ZERO { c } else { Vec2::X }
    }

    /// Time of impact in [0, 1] of a disc of `radius` moving from `from` by `delta`.
    fn cast_disc(&self, from: Vec2, delta: Vec2, radius: f32) -> Option<f32> {
        let ball = Ball::new(radius);
        let opts = ShapeCastOptions::with_max_time_of_impact(1.0);
        let hit = match self.shape {
            ObstacleShape::Disc { radius: r } => query::cast_shapes(
                &Pose::from_translation(from),
                delta,
                &ball,
                &self.pose(),
                Vec2::ZERO,
                &Ball::new(r),
                opts,
            ),
            ObstacleShape::Box { half_extents } => query::cast_shapes(
                &Pose::from_translation(from),
                delta,
                &ball,
                &self.pose(),
                Vec2::ZERO,
                &Cuboid::new(Vec2::from(half_extents)),
                opts,
            ),
        };
        match hit {
            Ok(Some(h)) => Some(h.time_of_impact),
            // Ball–ball and ball–cuboid are always supported; treat the impossible as a hit now.
            Err(_) => Some(0.0),
            Ok(None) => None,
        }
    }

    /// Distance along a ray from `origin` in unit direction `dir` to the obstacle, up to `max`.
    fn ray_distance(&self, origin: Vec2, dir: Vec2, max: f32) -> Option<f32> {
        let ray = Ray::new(origin, dir);
        match self.shape {
            ObstacleShape::Disc { radius } => {
                Ball::new(radius).cast_ray(&self.pose(), &ray, max, true)
            }
            ObstacleShape::Box { half_extents } => {
                Cuboid::new(Vec2::from(half_extents)).cast_ray(&self.pose(), &ray, max, true)
            }
        }
    }

    fn overlaps_aabb(&self, lo: Vec2, hi: Vec2) -> bool {
        let h = self.half_size();
        let (olo, ohi) = (self.center - h, self.center + h);
        olo.x <= hi.x && ohi.x >= lo.x && olo.y <= hi.y && ohi.y >= lo.y
    }
}

/// The world's rectangle and its static obstacles.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Map {
    pub width: f32,
    pub height: f32,
    /// Never changed once the map is queried (the obstacle grid is built on the first query).
    pub obstacles: Vec<Obstacle>,
    #[serde(skip)]
    index: LazyGrid,
}

/// The obstacle grid of a map, built on first use; not part of the map's value (two maps
/// with equal obstacles are equal whether or not either has built it).
#[derive(Debug, Clone, Default)]
struct LazyGrid(OnceLock<ObstacleGrid>);

impl PartialEq for LazyGrid {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// What lies near a point, gathered once for many queries from it (a range sensor's rays):
/// see [`Map::surroundings`].
#[derive(Debug, Clone, Default)]
pub struct Surroundings {
    reach: f32,
    /// Every robot whose centre is within this of `origin` is in `bodies` (reach + radius).
    body_limit: f32,
    origin: Vec2,
    obstacles: Vec<u32>,
    /// Each listed obstacle's bounding circle as seen from `origin`: the centre's offset
    /// and the circle's radius (for [`misses`]).
    obstacle_circles: Vec<(Vec2, f32)>,
    /// The gathered robots are the first `count` entries of `bodies` and of the three
    /// arrays below; the entries beyond are left over from other robots (the arrays are
    /// never shortened, so gathering writes without growing them).
    count: usize,
    bodies: Vec<Vec2>,
    /// Each body's offset from `origin` (x, y) and its squared length, one array each so
    /// that a ray's sure misses are found many bodies at a time.
    body_x: Vec<f32>,
    body_y: Vec<f32>,
    body_d2: Vec<f32>,
}

impl Surroundings {
    /// Where they were gathered from.
    pub fn origin(&self) -> Vec2 {
        self.origin
    }

    /// The robots gathered (centres, in the order given): every one whose squared centre
    /// distance from [`Surroundings::origin`] is at most [`Surroundings::body_limit`]
    /// squared, the one standing there included.
    pub fn bodies(&self) -> &[Vec2] {
        &self.bodies[..self.count]
    }

    /// The distance within which every robot was gathered, metres.
    pub fn body_limit(&self) -> f32 {
        self.body_limit
    }
}

impl Map {
    /// A map of `width` × `height` with `obstacles`.
    pub fn new(width: f32, height: f32, obstacles: Vec<Obstacle>) -> Map {
        Map {
            width,
            height,
            obstacles,
            index: LazyGrid::default(),
        }
    }

    fn grid(&self) -> &ObstacleGrid {
        let grid = self
            .index
            .0
            .get_or_init(|| ObstacleGrid::new(self.width, self.height, &self.obstacles));
        debug_assert_eq!(
            grid.len(),
            self.obstacles.len(),
            "obstacles changed after use"
        );
        grid
    }

    /// Calls `f` with every obstacle whose bounding box may overlap `[lo, hi]`, in index
    /// order, until it returns false; returns whether it never did.
    fn all_near(&self, lo: Vec2, hi: Vec2, mut f: impl FnMut(&Obstacle) -> bool) -> bool {
        if self.obstacles.len() <= super::obstacle_index::BRUTE_FORCE_MAX {
            return self.obstacles.iter().all(f);
        }
        thread_local! {
            static IDS: std::cell::RefCell<Vec<u32>> = const { std::cell::RefCell::new(Vec::new()) };
        }
        // `f` never asks the map again, so the buffer is free; should that change, a nested
        // query takes a fresh one instead of panicking.
        with_scratch(&IDS, |ids| {
            self.grid().candidates(lo, hi, ids);
            ids.iter().all(|&k| f(&self.obstacles[k as usize]))
        })
    }

    /// [`Map::all_near`] for an `f` whose answer does not depend on the order it is called
    /// in (a pure test, a minimum): the same obstacles, in the grid's cell order, read in
    /// place (no buffer, no sort).
    fn all_near_any_order(&self, lo: Vec2, hi: Vec2, mut f: impl FnMut(&Obstacle) -> bool) -> bool {
        if self.obstacles.len() <= super::obstacle_index::BRUTE_FORCE_MAX {
            return self.obstacles.iter().all(f);
        }
        let mut cells = 0;
        self.grid()
            .all_candidates(lo, hi, |k| f(&self.obstacles[k as usize]), &mut cells)
    }

    /// Smallest distance from `p` to any obstacle surface (infinite with no obstacles).
    pub fn obstacle_distance(&self, p: Vec2) -> f32 {
        self.obstacles
            .iter()
            .map(|o| o.distance_to_point(p))
            .fold(f32::INFINITY, f32::min)
    }

    /// Whether a disc of `radius` centred at `p` lies inside the world and keeps at least
    /// `gap` from every obstacle and wall.
    pub fn is_free(&self, p: Vec2, radius: f32, gap: f32) -> bool {
        let m = radius + gap;
        p.is_finite()
            && p.x >= m
            && p.y >= m
            && p.x <= self.width - m
            && p.y <= self.height - m
            && self.all_near_any_order(p - Vec2::splat(m), p + Vec2::splat(m), |o| {
                o.distance_to_point(p) >= m
            })
    }

    /// For every cell of the `nx` × `ny` raster of squares of side `cell` from the origin
    /// (row-major, `j * nx + i`), whether a disc of `radius` fits at the cell's centre
    /// `((i + ½)·cell, (j + ½)·cell)`: exactly `is_free(centre, radius, 0.0)` for each.
    ///
    /// Asking [`Map::is_free`] cell by cell looks up the obstacle grid once per cell; here
    /// each obstacle visits only the cells within [`FAR_CELL`] of its inflated bounding box,
    /// and tests those of them for which `is_free` would have tested it (a candidate of the
    /// cell's box, [`ObstacleGrid::cell_span`]), with the same test. A cell farther away
    /// passes that obstacle's test in any case (its distance exceeds the disc's radius by
    /// far more than f32 rounding in a world of at most 1000 m), so every cell's answer is
    /// the same conjunction `is_free` computes.
    pub fn free_cells(&self, radius: f32, cell: f32, nx: usize, ny: usize) -> Vec<bool> {
        let center =
            |i: usize, j: usize| Vec2::new((i as f32 + 0.5) * cell, (j as f32 + 0.5) * cell);
        let m = radius + 0.0;
        let (w, h) = (self.width, self.height);
        let mut free = Vec::with_capacity(nx * ny);
        for j in 0..ny {
            for i in 0..nx {
                let p = center(i, j);
                free.push(p.is_finite() && p.x >= m && p.y >= m && p.x <= w - m && p.y <= h - m);
            }
        }
        if nx == 0 || ny == 0 {
            return free;
        }
        let grid =
            (self.obstacles.len() > super::obstacle_index::BRUTE_FORCE_MAX).then(|| self.grid());
        // The grid cells each column's and each row's query box spans, as `is_free` would
        // compute them for a cell's box `[p − m, p + m]` (per axis: the same floats).
        let spans = |n: usize, axis: usize| -> Option<Vec<[usize; 2]>> {
            let g = grid?;
            (0..n)
                .map(|k| {
                    let v = (k as f32 + 0.5) * cell;
                    g.axis_span(v - m, v + m, axis)
                })
                .collect()
        };
        let (cols, rows) = (spans(nx, 0), spans(ny, 1));
        // One (obstacle, cell) pair: block the cell if `is_free` at its centre would test the
        // obstacle (`own`: the cells the obstacle is bucketed in) and find it within `m`.
        let test =
            |free: &mut [bool], o: &Obstacle, own: Option<[usize; 4]>, i: usize, j: usize| {
                let k = j * nx + i;
                if !free[k] {
                    return;
                }
                if let (Some([a0, a1, b0, b1]), Some(cols), Some(rows)) = (own, &cols, &rows) {
                    let ([c0, c1], [d0, d1]) = (cols[i], rows[j]);
                    if c1 < a0 || a1 < c0 || d1 < b0 || b1 < d0 {
                        return; // not a candidate of this cell's box: `is_free` never tests it
                    }
                }
                // `is_free`'s test, negated as it is there (`all(d >= m)`), NaN included.
                #[allow(clippy::neg_cmp_op_on_partial_ord)]
                let near = !(o.distance_to_point(center(i, j)) >= m);
                if near {
                    free[k] = false;
                }
            };
        let first = |v: f32, n: usize| ((v / cell - 0.5).floor().max(0.0) as usize).min(n - 1);
        let last = |v: f32, n: usize| ((v / cell - 0.5).ceil().max(0.0) as usize).min(n - 1);
        for o in &self.obstacles {
            let half = o.half_size();
            let own = grid.and_then(|g| g.cell_span(o.center - half, o.center + half));
            let reach = half + Vec2::splat(m + FAR_CELL);
            let (lo, hi) = (o.center - reach, o.center + reach);
            let [i0, i1, j0, j1] = if lo.is_finite() && hi.is_finite() {
                [
                    first(lo.x, nx),
                    last(hi.x, nx),
                    first(lo.y, ny),
                    last(hi.y, ny),
                ]
            } else {
                // Cannot happen for a checked obstacle; every cell then, like `is_free`.
                [0, nx - 1, 0, ny - 1]
            };
            for j in j0..=j1 {
                for i in i0..=i1 {
                    test(&mut free, o, own, i, j);
                }
            }
        }
        free
    }

    /// Whether `p` is an accessible desired position: a disc of `clearance` fits there.
    pub fn is_accessible(&self, p: Vec2, clearance: f32) -> bool {
        self.is_free(p, clearance, 0.0)
    }

    /// Sweep a disc of `radius` from `from` by `delta` against walls, obstacles and the robot
    /// discs `robots` (centres, each of `radius`). The disc stops just short of the first
    /// contact; the returned end always keeps [`CONTACT_GAP`] to everything.
    ///
    /// `from` must itself be free (it is, for every pose this module ever returned).
    pub fn sweep_disc(&self, from: Vec2, delta: Vec2, radius: f32, robots: &[Vec2]) -> Sweep {
        let len = delta.length();
        if !delta.is_finite() || len <= f32::EPSILON {
            return Sweep {
                end: from,
                contact: None,
                normal: Vec2::ZERO,
            };
        }
        let mut t_hit = 1.0f32;
        let mut contact = None;
        let mut normal = Vec2::ZERO;
        let mut consider = |t: f32, kind: Contact, n: Vec2| {
            if contact.is_none() || t < t_hit {
                t_hit = t;
                contact = Some(kind);
                normal = n;
            }
        };
        // Walls: the centre stays within [radius, W − radius] × [radius, H − radius].
        let lo = Vec2::splat(radius + CONTACT_GAP);
        let hi = Vec2::new(self.width, self.height) - lo;
        for axis in 0..2 {
            let (p, d) = (from[axis], delta[axis]);
            if d > 0.0 && p + d > hi[axis] {
                let mut n = Vec2::ZERO;
                n[axis] = -1.0;
                consider(((hi[axis] - p) / d).max(0.0), Contact::Obstacle, n);
            } else if d < 0.0 && p + d < lo[axis] {
                let mut n = Vec2::ZERO;
                n[axis] = 1.0;
                consider(((lo[axis] - p) / d).max(0.0), Contact::Obstacle, n);
            }
        }
        let end = from + delta;
        let slo = from.min(end) - Vec2::splat(radius + CONTACT_SKIN);
        let shi = from.max(end) + Vec2::splat(radius + CONTACT_SKIN);
        self.all_near(slo, shi, |o| {
            if o.overlaps_aabb(slo, shi)
                && let Some(t) = o.cast_disc(from, delta, radius)
            {
                let at = from + delta * t;
                consider(t, Contact::Obstacle, o.outward_normal(at));
            }
            true
        });
        // Only robots that the move (and the gap it keeps) can reach, gathered into a
        // buffer of this thread (a fresh one should the buffer be in use).
        thread_local! {
            static NEAR: std::cell::RefCell<Vec<Vec2>> = const { std::cell::RefCell::new(Vec::new()) };
        }
        let reach = len + 2.0 * radius + CONTACT_SKIN + CONTACT_GAP;
        with_scratch(&NEAR, |near| {
            gather_within(robots, from, reach, near);
            self.sweep_robots(from, delta, radius, near, t_hit, contact, normal)
        })
    }

    /// The rest of [`Map::sweep_disc`] once walls and obstacles gave `t_hit`, `contact` and
    /// `normal`: the robots `near` (those the move can reach), then the stop short of the
    /// first contact.
    #[allow(clippy::too_many_arguments)]
    fn sweep_robots(
        &self,
        from: Vec2,
        delta: Vec2,
        radius: f32,
        near: &[Vec2],
        mut t_hit: f32,
        mut contact: Option<Contact>,
        mut normal: Vec2,
    ) -> Sweep {
        let len = delta.length();
        let mut consider = |t: f32, kind: Contact, n: Vec2| {
            if contact.is_none() || t < t_hit {
                t_hit = t;
                contact = Some(kind);
                normal = n;
            }
        };
        let robots = near;
        for &r in robots {
            if (r - from).length_squared() < 1e-12 {
                continue; // the mover itself
            }
            if let Some(t) = disc_disc_toi(from, delta, r, 2.0 * radius) {
                let at = from + delta * t;
                consider(t, Contact::Robot, (at - r).normalize_or_zero());
            }
        }
        let mut t = if contact.is_some() {
            (t_hit - CONTACT_SKIN / len).max(0.0)
        } else {
            1.0
        };
        // Guard against rounding: back off until the end keeps the gap (the start does).
        let mut end = from + delta * t;
        let mut tries = 0;
        while !self.keeps_gap(end, radius, robots, from) && tries < 40 {
            t *= 0.5;
            end = from + delta * t;
            tries += 1;
        }
        if tries == 40 {
            end = from;
        }
        if contact.is_none() && t < 1.0 {
            contact = Some(Contact::Obstacle);
        }
        Sweep {
            end,
            contact,
            normal,
        }
    }

    /// Whether a disc at `p` keeps the contact gap to walls, obstacles and robots other than
    /// the one standing at `me`.
    pub fn keeps_gap(&self, p: Vec2, radius: f32, robots: &[Vec2], me: Vec2) -> bool {
        self.is_free(p, radius, CONTACT_GAP * 0.5)
            && robots.iter().all(|&r| {
                (r - me).length_squared() < 1e-12
                    || (p - r).length() >= 2.0 * radius + CONTACT_GAP * 0.5
            })
    }

    /// The reading of a range sensor at `origin` along unit `dir`: the distance to the
    /// nearest wall, obstacle or robot disc (each of `robot_radius`), capped at `max`.
    pub fn ray_distance(
        &self,
        origin: Vec2,
        dir: Vec2,
        max: f32,
        robots: &[Vec2],
        robot_radius: f32,
    ) -> f32 {
        let mut best = self.wall_distance(origin, dir, max);
        let end = origin + dir * best;
        // A minimum: parry's hit time of each shape does not depend on the cap it is given
        // (the cap only filters), so any order gives the same reading.
        self.all_near_any_order(origin.min(end), origin.max(end), |o| {
            if let Some(t) = o.ray_distance(origin, dir, best) {
                best = best.min(t);
            }
            true
        });
        ray_bodies(origin, dir, best, robots, robot_radius)
    }

    /// Indices of the obstacles whose bounding box may overlap `[lo, hi]`, ascending, without
    /// repeats, into `out` (cleared first): every obstacle of a small map, the grid's
    /// candidates of a large one. A superset of those that do overlap, so a filter over it
    /// answers what the same filter over every obstacle answers, in the same order.
    pub fn obstacles_overlapping(&self, lo: Vec2, hi: Vec2, out: &mut Vec<u32>) {
        if self.obstacles.len() <= super::obstacle_index::BRUTE_FORCE_MAX {
            out.clear();
            out.extend(0..self.obstacles.len() as u32);
        } else {
            self.grid().candidates(lo, hi, out);
        }
    }

    /// Gathers what a sensor at `origin` with rays up to `reach` can see: the obstacles and
    /// the robot discs (centres `robots`, each of `robot_radius`) within reach. O(robots) once,
    /// then each [`Map::ray_distance_in`] costs what is near, not what exists.
    pub fn surroundings(
        &self,
        origin: Vec2,
        reach: f32,
        robots: &[Vec2],
        robot_radius: f32,
        out: &mut Surroundings,
    ) {
        self.surroundings_and_near(
            origin,
            reach,
            robots,
            robot_radius,
            out,
            -1.0,
            &mut Vec::new(),
        );
    }

    /// [`Map::surroundings`], and in the same pass over `robots` the robots a neighbour
    /// search wants: every one whose squared centre distance `d2` from `origin` satisfies
    /// `1e-12 <= d2 <= range2` (not the robot standing at `origin`), as `(d2, slot)` in slot
    /// order, into `near` (cleared first). `d2` is the float `(b - origin).length_squared()`,
    /// the one a scan of its own would compute. One pass instead of two: both grow with the
    /// number of robots (BENCHMARKS.md, "In-process cost per robot-tick").
    #[allow(clippy::too_many_arguments)]
    pub fn surroundings_and_near(
        &self,
        origin: Vec2,
        reach: f32,
        robots: &[Vec2],
        robot_radius: f32,
        out: &mut Surroundings,
        range2: f32,
        near: &mut Vec<(f32, usize)>,
    ) {
        out.reach = reach;
        let r = Vec2::splat(reach);
        if self.obstacles.len() <= super::obstacle_index::BRUTE_FORCE_MAX {
            // Few obstacles: those whose bounding box meets the reach square (no ray of
            // length ≤ reach can meet another, so the readings are the same), in index order.
            out.obstacles.clear();
            out.obstacles.extend(
                self.obstacles
                    .iter()
                    .enumerate()
                    .filter(|(_, o)| {
                        let gap = (o.center - origin).abs() - o.half_size();
                        gap.x <= reach && gap.y <= reach
                    })
                    .map(|(k, _)| k as u32),
            );
        } else {
            // In cell order: the rays take a minimum over them (see `ray_distance`). The
            // cells hold obstacles far beyond the reach too; kept are those whose box comes
            // within the reach (and [`MISS_SLACK`], for rounding) on both axes, as above.
            self.grid()
                .candidates_unordered(origin - r, origin + r, &mut out.obstacles);
            let obstacles = &self.obstacles;
            let within = reach + MISS_SLACK;
            out.obstacles.retain(|&k| {
                let o = &obstacles[k as usize];
                let gap = (o.center - origin).abs() - o.half_size();
                gap.x <= within && gap.y <= within
            });
        }
        let limit = reach + robot_radius;
        let limit2 = limit * limit;
        out.body_limit = limit;
        out.origin = origin;
        // Without branches: every robot is written at the next free entry of each list,
        // which only the robots kept advance. Whether a robot of a pack is within reach is
        // close to a coin toss, which a branch per robot mispredicts (BENCHMARKS.md,
        // "In-process cost per robot-tick ... third stop"); the lists kept are the same.
        let n = robots.len();
        if out.bodies.len() < n {
            out.bodies.resize(n, Vec2::ZERO);
            out.body_x.resize(n, 0.0);
            out.body_y.resize(n, 0.0);
            out.body_d2.resize(n, 0.0);
        }
        if near.len() < n {
            near.resize(n, (0.0, 0));
        }
        let (bodies, xs) = (&mut out.bodies[..n], &mut out.body_x[..n]);
        let (ys, d2s) = (&mut out.body_y[..n], &mut out.body_d2[..n]);
        let close = &mut near[..n];
        let (mut kept, mut within) = (0, 0);
        for (j, &b) in robots.iter().enumerate() {
            let d = b - origin;
            let d2 = d.length_squared();
            // `kept` and `within` are at most `j`, below `n`.
            bodies[kept] = b;
            xs[kept] = d.x;
            ys[kept] = d.y;
            d2s[kept] = d2;
            kept += usize::from(d2 <= limit2);
            close[within] = (d2, j);
            within += usize::from(d2 >= 1e-12 && d2 <= range2);
        }
        out.count = kept;
        near.truncate(within);
        out.obstacle_circles.clear();
        out.obstacle_circles.extend(out.obstacles.iter().map(|&k| {
            let o = &self.obstacles[k as usize];
            (o.center - origin, o.half_size().length())
        }));
    }

    /// [`Map::ray_distance`] from the `origin` of `near` (gathered by [`Map::surroundings`]
    /// with a reach of at least `max`): the same reading, bit for bit.
    pub fn ray_distance_in(
        &self,
        near: &Surroundings,
        origin: Vec2,
        dir: Vec2,
        max: f32,
        robot_radius: f32,
    ) -> f32 {
        debug_assert!(max <= near.reach, "a ray longer than the gathered reach");
        let mut best = self.wall_distance(origin, dir, max);
        // The offsets were taken from this origin: shapes the ray surely misses (or meets
        // only beyond the reading so far) are passed over without parry's exact cast, which
        // would find no hit below `best` for them either.
        let same = origin == near.origin && is_unit(dir);
        for (&k, &(offset, rho)) in near.obstacles.iter().zip(&near.obstacle_circles) {
            if same && misses(offset, rho, dir, best) {
                continue;
            }
            if let Some(t) = self.obstacles[k as usize].ray_distance(origin, dir, best) {
                best = best.min(t);
            }
        }
        let ball = Ball::new(robot_radius);
        let ray = Ray::new(origin, dir);
        if !same {
            return ray_bodies(origin, dir, best, near.bodies(), robot_radius);
        }
        // 64 bodies at a time: a mask of those the ray may meet before the reading at the
        // chunk's start ([`misses`]'s test, without branches), then parry's exact cast for
        // each of them in index order. The reading is a minimum (parry's hit time does not
        // depend on the cap it is given), so skipping a body that cannot lower it changes
        // no bit.
        let r2 = robot_radius * robot_radius + MISS_SLACK;
        for base in (0..near.count).step_by(64) {
            let end = (base + 64).min(near.count);
            let beyond = best + MISS_SLACK + robot_radius;
            // One byte per body (1: may meet), eight bodies to a word when read back: a
            // store the compiler vectorises, where shifting bits into one word was not.
            let mut may = [0u8; 64];
            for (flag, ((&x, &y), &d2)) in may.iter_mut().zip(
                near.body_x[base..end]
                    .iter()
                    .zip(&near.body_y[base..end])
                    .zip(&near.body_d2[base..end]),
            ) {
                let along = x * dir.x + y * dir.y;
                let miss = (d2 > r2) & ((d2 - along * along > r2) | (along < -MISS_SLACK))
                    | (along > beyond);
                *flag = u8::from(!miss);
            }
            let mut mask = 0u64;
            for (w, word) in may.chunks_exact(8).enumerate() {
                let bytes = u64::from_le_bytes(word.try_into().unwrap_or([0; 8]));
                if bytes != 0 {
                    // Byte b of the word (0 or 1) becomes bit 8w + b of the mask.
                    let packed = (bytes.wrapping_mul(0x0102_0408_1020_4080) >> 56) as u8;
                    mask |= u64::from(packed) << (8 * w);
                }
            }
            while mask != 0 {
                let i = base + mask.trailing_zeros() as usize;
                mask &= mask - 1;
                // The mask's last clause again against the reading so far (it only shrinks):
                // a body whose nearest point lies beyond it cannot lower it.
                let along = near.body_x[i] * dir.x + near.body_y[i] * dir.y;
                if along > best + MISS_SLACK + robot_radius {
                    continue;
                }
                best = ray_body(&ball, &ray, near.bodies[i], best);
            }
        }
        best
    }

    /// The distance along a ray from `origin` in unit direction `dir` to the world's edge,
    /// capped at `max`.
    fn wall_distance(&self, origin: Vec2, dir: Vec2, max: f32) -> f32 {
        let mut best = max;
        for axis in 0..2 {
            let bound = if dir[axis] > 0.0 {
                Some((self.dims()[axis] - origin[axis]) / dir[axis])
            } else if dir[axis] < 0.0 {
                Some(-origin[axis] / dir[axis])
            } else {
                None
            };
            if let Some(t) = bound {
                best = best.min(t.max(0.0));
            }
        }
        best
    }

    /// (W, H) as a vector.
    pub fn dims(&self) -> Vec2 {
        Vec2::new(self.width, self.height)
    }
}

/// The reading `best` of a ray from `origin` along `dir`, shortened by the robot discs it
/// meets (the robot standing at `origin` excluded).
/// Calls `f` with the thread's scratch buffer `key` (allocation-free on the hot path), or
/// with a fresh one should the thread's be in use by a caller up the stack.
pub(crate) fn with_scratch<T: 'static, R>(
    key: &'static std::thread::LocalKey<std::cell::RefCell<Vec<T>>>,
    f: impl FnOnce(&mut Vec<T>) -> R,
) -> R {
    key.with(|cell| match cell.try_borrow_mut() {
        Ok(mut held) => f(&mut held),
        Err(_) => f(&mut Vec::new()),
    })
}

/// Fills `out` with the `bodies` within `reach` of `centre` (inclusive), in their order.
pub(crate) fn gather_within(bodies: &[Vec2], centre: Vec2, reach: f32, out: &mut Vec<Vec2>) {
    out.clear();
    out.extend(
        bodies
            .iter()
            .copied()
            .filter(|&b| (b - centre).length_squared() <= reach * reach),
    );
}

fn ray_bodies(origin: Vec2, dir: Vec2, mut best: f32, robots: &[Vec2], radius: f32) -> f32 {
    let ball = Ball::new(radius);
    let ray = Ray::new(origin, dir);
    for &r in robots {
        best = ray_body(&ball, &ray, r, best);
    }
    best
}

/// `best` shortened to where `ray` meets the disc `ball` at `r`, if it does before `best`
/// (not the robot standing at the ray's origin).
#[inline]
fn ray_body(ball: &Ball, ray: &Ray, r: Vec2, best: f32) -> f32 {
    if (r - ray.origin).length_squared() < 1e-12 {
        return best;
    }
    match ball.cast_ray(&Pose::from_translation(r), ray, best, true) {
        Some(t) => best.min(t),
        None => best,
    }
}

/// Slack of [`misses`], metres (squared metres for the squared distance): far above f32
/// rounding of distances of a few metres (~10⁻⁶), far below the sizes of bodies.
const MISS_SLACK: f32 = 1e-3;

/// Whether `dir` is a unit vector to within f32 rounding (what [`misses`] assumes).
fn is_unit(dir: Vec2) -> bool {
    (dir.length_squared() - 1.0).abs() <= 1e-5
}

/// Whether a ray along unit `dir` from the origin surely neither meets the disc of radius
/// `rho` centred at `offset` nor meets it before `best`, with [`MISS_SLACK`] to spare: the
/// line passes farther than `rho` from the centre, or the disc lies behind the origin (which
/// is outside it), or its nearest point lies beyond `best`. A disc around a shape's bounding
/// box stands for the shape. Never true for a disc that contains the origin.
#[inline]
fn misses(offset: Vec2, rho: f32, dir: Vec2, best: f32) -> bool {
    let along = offset.dot(dir);
    let d2 = offset.length_squared();
    let r2 = rho * rho + MISS_SLACK;
    // Evaluated without short cuts: one branch on the answer, not one per clause.
    (d2 > r2) & ((d2 - along * along > r2) | (along < -MISS_SLACK))
        | (along - rho > best + MISS_SLACK)
}

/// Time of impact in [0, 1] of a point moving from `p` by `d` against a disc of radius `rr`
/// at `c` (two robot discs of radius r are a point against a disc of 2r).
fn disc_disc_toi(p: Vec2, d: Vec2, c: Vec2, rr: f32) -> Option<f32> {
    let m = p - c;
    let a = d.dot(d);
    let b = m.dot(d);
    let cc = m.dot(m) - rr * rr;
    if cc <= 0.0 {
        // Already touching: a hit only when moving inward.
        return if b < 0.0 { Some(0.0) } else { None };
    }
    if b >= 0.0 || a <= 0.0 {
        return None;
    }
    let disc = b * b - a * cc;
    if disc < 0.0 {
        return None;
    }
    let t = (-b - disc.sqrt()) / a;
    (t <= 1.0).then_some(t.max(0.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map() -> Map {
        Map::new(
            10.0,
            10.0,
            vec![
                Obstacle {
                    center: Vec2::new(5.0, 5.0),
                    shape: ObstacleShape::Disc { radius: 1.0 },
                },
                Obstacle {
                    center: Vec2::new(2.0, 8.0),
                    shape: ObstacleShape::Box {
                        half_extents: [1.0, 0.5],
                    },
                },
            ],
        )
    }

    #[test]
    fn sweep_stops_short_of_a_disc_and_a_box() {
        let m = map();
        let s = m.sweep_disc(Vec2::new(1.0, 5.0), Vec2::new(6.0, 0.0), 0.25, &[]);
        assert_eq!(s.contact, Some(Contact::Obstacle));
        assert!((s.end.x - 3.75).abs() < 0.01, "{:?}", s.end);
        assert!(m.is_free(s.end, 0.25, 0.0));
        let s = m.sweep_disc(Vec2::new(2.0, 5.0), Vec2::new(0.0, 4.0), 0.25, &[]);
        assert_eq!(s.contact, Some(Contact::Obstacle));
        assert!((s.end.y - 7.25).abs() < 0.01, "{:?}", s.end);
        assert!(s.normal.y < -0.9);
    }

    #[test]
    fn sweep_stops_at_walls_and_robots() {
        let m = map();
        let s = m.sweep_disc(Vec2::new(9.0, 1.0), Vec2::new(2.0, 0.0), 0.25, &[]);
        assert!(s.end.x <= 9.75 && s.end.x > 9.7);
        let s = m.sweep_disc(
            Vec2::new(7.0, 1.0),
            Vec2::new(2.0, 0.0),
            0.25,
            &[Vec2::new(7.0, 1.0), Vec2::new(8.5, 1.0)],
        );
        assert_eq!(s.contact, Some(Contact::Robot));
        assert!((s.end.x - 8.0).abs() < 0.01);
    }

    #[test]
    fn ray_reads_walls_and_obstacles() {
        let m = map();
        let d = m.ray_distance(Vec2::new(1.0, 5.0), Vec2::X, 20.0, &[], 0.25);
        assert!((d - 3.0).abs() < 1e-4);
        let d = m.ray_distance(Vec2::new(1.0, 5.0), -Vec2::X, 20.0, &[], 0.25);
        assert!((d - 1.0).abs() < 1e-4);
    }

    /// A map with more obstacles than the brute-force limit, so queries go through the grid.
    fn crowded() -> Map {
        scattered(120)
    }

    /// `count` obstacles spread over 60 × 40 m.
    fn scattered(count: usize) -> Map {
        let obstacles = (0..count)
            .map(|k| {
                let f = k as f32;
                Obstacle {
                    center: Vec2::new(1.0 + (f * 7.31) % 58.0, 1.0 + (f * 3.17) % 38.0),
                    shape: if k % 2 == 0 {
                        ObstacleShape::Disc {
                            radius: 0.3 + (k % 4) as f32 * 0.15,
                        }
                    } else {
                        ObstacleShape::Box {
                            half_extents: [0.4, 0.2 + (k % 3) as f32 * 0.2],
                        }
                    },
                }
            })
            .collect();
        Map::new(60.0, 40.0, obstacles)
    }

    #[test]
    fn grid_queries_answer_exactly_what_testing_every_obstacle_answers() {
        // The grid (120 obstacles) and the brute-force list filtered by reach (12).
        for m in [crowded(), scattered(12)] {
            grid_queries_match_brute_force(&m);
        }
    }

    #[test]
    fn free_cells_answer_is_free_cell_by_cell() {
        let mut maps = vec![crowded(), scattered(12), scattered(400)];
        // Random maps of the grown world (256 hunters' worth of obstacles) and the default.
        for (hunters, seed) in [(4, 0), (64, 3), (256, 1)] {
            let mut cfg = crate::config::Config {
                hunters,
                ..crate::config::Config::default()
            };
            cfg.world.area_per_hunter = Some(100.0);
            cfg.scale_world();
            let mut rng = crate::seeding::owner_rng(seed, crate::seeding::Owner::Map);
            maps.push(super::super::mapgen::random_map(&cfg, &mut rng, &[]).expect("map"));
        }
        for m in &maps {
            // Odd cells and radii too, so that centres fall on every side of the boundaries.
            for (radius, cell) in [(0.25, 0.2), (0.3, 0.137), (0.05, 0.5), (1.2, 0.21)] {
                let nx = (m.width / cell).floor() as usize;
                let ny = (m.height / cell).floor() as usize;
                let got = m.free_cells(radius, cell, nx, ny);
                assert_eq!(got.len(), nx * ny);
                for j in 0..ny {
                    for i in 0..nx {
                        let c = Vec2::new((i as f32 + 0.5) * cell, (j as f32 + 0.5) * cell);
                        assert_eq!(got[j * nx + i], m.is_free(c, radius, 0.0), "{c} r {radius}");
                    }
                }
            }
        }
    }

    fn grid_queries_match_brute_force(m: &Map) {
        let robots: Vec<Vec2> = (0..50)
            .map(|k| Vec2::new((k as f32 * 11.3) % 60.0, (k as f32 * 5.7) % 40.0))
            .collect();
        let mut near = Surroundings::default();
        let mut total_near = 0;
        for q in 0..400 {
            let f = q as f32;
            let p = Vec2::new((f * 1.93) % 60.0, (f * 2.71) % 40.0);
            let brute_free = p.x >= 0.3
                && p.y >= 0.3
                && p.x <= 59.7
                && p.y <= 39.7
                && m.obstacles.iter().all(|o| o.distance_to_point(p) >= 0.3);
            assert_eq!(m.is_free(p, 0.3, 0.0), brute_free, "{p}");
            let dir = Vec2::from_angle(f * 0.37);
            let mut brute = 6.0f32;
            for axis in 0..2 {
                if dir[axis] > 0.0 {
                    brute = brute.min(((m.dims()[axis] - p[axis]) / dir[axis]).max(0.0));
                } else if dir[axis] < 0.0 {
                    brute = brute.min((-p[axis] / dir[axis]).max(0.0));
                }
            }
            for o in &m.obstacles {
                if let Some(t) = o.ray_distance(p, dir, brute) {
                    brute = brute.min(t);
                }
            }
            let brute = ray_bodies(p, dir, brute, &robots, 0.25);
            let got = m.ray_distance(p, dir, 6.0, &robots, 0.25);
            assert_eq!(got.to_bits(), brute.to_bits(), "{p} {dir}");
            m.surroundings(p, 6.0, &robots, 0.25, &mut near);
            let fan = m.ray_distance_in(&near, p, dir, 6.0, 0.25);
            assert_eq!(fan.to_bits(), brute.to_bits(), "{p} {dir}");
            // The same readings with the neighbour candidates gathered in the same pass, and
            // those candidates are what a scan of every robot keeps, in slot order.
            let mut around = Vec::new();
            let range2 = 4.0 * 4.0;
            m.surroundings_and_near(p, 6.0, &robots, 0.25, &mut near, range2, &mut around);
            let fan = m.ray_distance_in(&near, p, dir, 6.0, 0.25);
            assert_eq!(fan.to_bits(), brute.to_bits(), "{p} {dir}");
            let scan: Vec<(f32, usize)> = robots
                .iter()
                .enumerate()
                .map(|(j, &b)| ((b - p).length_squared(), j))
                .filter(|&(d2, _)| d2 >= 1e-12 && d2 <= range2)
                .collect();
            assert_eq!(around, scan, "{p}");
            total_near += around.len();
        }
        assert!(total_near > 0, "some queries had robots within 4 m");
    }
}
