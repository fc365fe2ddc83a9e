//! Pictures of a hunt for `render()`: an RGB image (`rgb_array`) and a text grid (`ansi`).
//!
//! Both are drawn from the world's public state only (map, poses, target), top row = the
//! world's top edge (largest y). They change nothing and draw nothing random.

use glam::Vec2;
use hfc_core::world::World;

const FREE: [u8; 3] = [245, 245, 240];
const OBSTACLE: [u8; 3] = [90, 90, 100];
const HUNTER: [u8; 3] = [30, 110, 220];
const TARGET: [u8; 3] = [220, 40, 40];

/// The world as an RGB image `width_px` wide (height by the aspect ratio): row-major
/// `height × width × 3` bytes, and its height.
pub fn rgb(world: &World, width_px: usize) -> (Vec<u8>, usize) {
    let map = world.map();
    let w = width_px.max(8);
    let scale = map.width / w as f32;
    let h = ((map.height / scale).round() as usize).max(8);
    let radius = world.config().world.robot_radius.max(scale);
    let target_r = world.config().target.radius.max(2.0 * scale);
    let targets = world.target_positions();
    let mut img = vec![0u8; w * h * 3];
    for row in 0..h {
        for col in 0..w {
            let p = Vec2::new(
                (col as f32 + 0.5) * scale,
                map.height - (row as f32 + 0.5) * scale,
            );
            let colour = if world.poses().iter().any(|q| (*q - p).length() <= radius) {
                HUNTER
            } else if targets.iter().any(|t| (*t - p).length() <= target_r) {
                TARGET
            } else if map.obstacle_distance(p) <= 0.0 {
                OBSTACLE
            } else {
                FREE
            };
            let at = (row * w + col) * 3;
            img[at..at + 3].copy_from_slice(&colour);
        }
    }
    (img, h)
}

/// The world as `cols` columns of text: `#` obstacle, `0`–`9` / `*` hunters by slot, `T` a
/// free target, `t` a captured one, `.` free; a status line first.
pub fn ansi(world: &World, cols: usize) -> String {
    let map = world.map();
    let cols = cols.max(8);
    let cell = map.width / cols as f32;
    // Terminal cells are about twice as tall as wide.
    let rows = ((map.height / (2.0 * cell)).round() as usize).max(4);
    let cell_h = map.height / rows as f32;
    let mut grid = vec![vec!['.'; cols]; rows];
    for (r, line) in grid.iter_mut().enumerate() {
        for (c, ch) in line.iter_mut().enumerate() {
            let p = Vec2::new(
                (c as f32 + 0.5) * cell,
                map.height - (r as f32 + 0.5) * cell_h,
            );
            if map.obstacle_distance(p) <= 0.0 {
                *ch = '#';
            }
        }
    }
    let mut put = |p: Vec2, ch: char| {
        let c = ((p.x / cell) as usize).min(cols - 1);
        let r = (((map.height - p.y) / cell_h) as usize).min(rows - 1);
        grid[r][c] = ch;
    };
    for (t, caught) in world
        .target_positions()
        .into_iter()
        .zip(world.targets_captured())
    {
        put(t, if caught { 't' } else { 'T' });
    }
    for (i, p) in world.poses().iter().enumerate() {
        put(*p, char::from_digit(i as u32, 10).unwrap_or('*'));
    }
    let s = world.summary();
    let mut out = format!(
        "iteration {} tick {} captured {} collisions {}\n",
        s.iterations,
        s.ticks,
        s.captured,
        s.collisions.obstacle + s.collisions.robot
    );
    for line in grid {
        out.extend(line);
        out.push('\n');
    }
    out
}
