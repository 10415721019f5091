//! The map views the collision kernel is generic over: [`MapView`] (what the kernel reads of a
//! pair of body maps), implemented by the plain [`BodyMaps`] and by the packed [`PackedMaps`]
//! (issue 18's record: each pixel's 2×2 bilinear cell, the bounds of the surface around it and
//! its normal in one 32-byte line, built once per bake). The surface rule (bilinear between
//! covered pixel centres, the pixel's own depth at silhouettes) and the one-sided inside test of
//! Eq. (4) are written here once, as provided methods over a view's raw reads, so every view
//! answers bit for bit the same.
//!
//! A view may also answer bounds of the surface ([`MapView::pixel_bounds`],
//! [`MapView::rect_floor`]) by which the kernel passes over work whose outcome they settle (a
//! walk pixel the segment is clearly in front of or behind, a step clear of the surface on one
//! map). Only the packed view has them; the plain maps answer "no bound", so the two views
//! running the same kernel bit for bit is also the check that the bounds change no answer.
//!
//! A future layered view (k depth layers per camera, inside = an odd number of layers in front
//! of the point) implements [`MapView::inside_side`] by parity and serves the walk its first
//! layer through [`MapView::cell`]; the kernel asks nothing else of a view.

use super::frame::{BodyFrame, Side};
use super::maps::{decode_normal, BodyMaps, FAR};
use glam::Vec3;

/// `x.floor() as i32`, exactly (saturating, NaN → 0), without a libm call (the default x86-64
/// target has no SSE4.1 `roundss`, so `f32::floor` is a call).
#[inline(always)]
pub fn floor_i32(x: f32) -> i32 {
    let t = x as i32;
    if (t as f32) > x {
        t.saturating_sub(1)
    } else {
        t
    }
}

/// The 2×2 cell of depths whose lower-left pixel is `(x0, y0)`: `[d00, d10, d01, d11]` for the
/// pixels `(x0, y0)`, `(x0 + 1, y0)`, `(x0, y0 + 1)`, `(x0 + 1, y0 + 1)`; [`FAR`] for a pixel
/// outside the map or empty.
pub type Cell = [f32; 4];

/// Where image point `(x, y)` (pixels) sits among the pixel centres: the cell with lower-left
/// pixel `(x0, y0)` and the point's fractions `(fx, fy)` across it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellAt {
    /// Lower-left pixel of the cell.
    pub x0: i32,
    /// Lower-left pixel of the cell.
    pub y0: i32,
    /// Fraction across the cell in x, 0..1.
    pub fx: f32,
    /// Fraction across the cell in y, 0..1.
    pub fy: f32,
}

impl CellAt {
    /// The cell around image point `(x, y)`.
    #[inline(always)]
    pub fn of(x: f32, y: f32) -> CellAt {
        let (u, v) = (x - 0.5, y - 0.5);
        let (x0, y0) = (floor_i32(u), floor_i32(v));
        CellAt {
            x0,
            y0,
            fx: u - x0 as f32,
            fy: v - y0 as f32,
        }
    }
}

/// The surface rule: the depth a map's surface has at the point `at` locates, read as pixel
/// `(ix, iy)`, from the cell `c` around the point. [`FAR`] when that pixel is empty; otherwise
/// bilinear between the four pixel centres when all four are covered (a continuous surface,
/// not a staircase of pixels), and the pixel's own depth at silhouettes, where a neighbour is
/// empty. `own` reads pixel `(ix, iy)` when it is not a corner of the cell (a walk's border
/// point); selects, not branches, otherwise, so the CPU can run ahead to the next read.
#[inline(always)]
pub fn surface_in_cell(c: Cell, at: &CellAt, ix: i32, iy: i32, own: impl FnOnce() -> f32) -> f32 {
    let [d00, d10, d01, d11] = c;
    let (ox, oy) = (ix.wrapping_sub(at.x0) as u32, iy.wrapping_sub(at.y0) as u32);
    let own = if ox <= 1 && oy <= 1 {
        let row = if oy == 0 { (d00, d10) } else { (d01, d11) };
        if ox == 0 {
            row.0
        } else {
            row.1
        }
    } else {
        own()
    };
    let a = d00 + (d10 - d00) * at.fx;
    let b = d01 + (d11 - d01) * at.fx;
    let bilinear = a + (b - a) * at.fy;
    let hole = (d00 >= FAR) | (d10 >= FAR) | (d01 >= FAR) | (d11 >= FAR);
    let lit = if hole { own } else { bilinear };
    if own >= FAR {
        FAR
    } else {
        lit
    }
}

/// Eq. (4) on one side for image point `i` whose cell `c` has been read (see [`CellAt`]):
/// the point's pixel is covered and the point is at or behind the surface (`z >= d`). `own`
/// reads a pixel as in [`surface_in_cell`].
#[inline(always)]
pub fn inside_in_cell(c: Cell, at: &CellAt, i: Vec3, own: impl FnOnce(i32, i32) -> f32) -> bool {
    let (ix, iy) = (floor_i32(i.x), floor_i32(i.y));
    let d = surface_in_cell(c, at, ix, iy, || own(ix, iy));
    d < FAR && i.z >= d
}

/// What the collision kernel reads of a pair of body maps. Required methods are raw reads;
/// the provided ones are the surface and inside rules, written once for every view.
pub trait MapView: Sync {
    /// The maps' camera frame, side in pixels and the offset ε they were baked with (metres).
    fn header(&self) -> (&BodyFrame, u32, f32);
    /// Normalised depth of pixel `(x, y)`: [`FAR`] where empty or outside the map.
    fn depth_at(&self, side: Side, x: i32, y: i32) -> f32;
    /// The bilinear cell with lower-left pixel `(x0, y0)`, see [`Cell`].
    fn cell(&self, side: Side, x0: i32, y0: i32) -> Cell;
    /// Unit world normal of pixel `(x, y)`, None where the map is empty or outside it.
    fn normal_at(&self, side: Side, x: i32, y: i32) -> Option<Vec3>;

    /// Camera placement and Eq. (3) transforms.
    #[inline(always)]
    fn frame(&self) -> &BodyFrame {
        self.header().0
    }

    /// Map side, pixels.
    #[inline(always)]
    fn size(&self) -> u32 {
        self.header().1
    }

    /// Offset ε the body was baked with, metres.
    #[inline(always)]
    fn epsilon_m(&self) -> f32 {
        self.header().2
    }

    /// The surface depth at image point `(x, y)` (pixels) read as pixel `(ix, iy)`, see
    /// [`surface_in_cell`]: one cell read in the common case (pixel `(ix, iy)` a corner of the
    /// cell around `(x, y)`).
    #[inline(always)]
    fn surface_depth_in(&self, side: Side, ix: i32, iy: i32, x: f32, y: f32) -> f32 {
        let at = CellAt::of(x, y);
        surface_in_cell(self.cell(side, at.x0, at.y0), &at, ix, iy, || {
            self.depth_at(side, ix, iy)
        })
    }

    /// [`Self::surface_depth_in`] at the pixel that contains `(x, y)`.
    #[inline(always)]
    fn surface_depth(&self, side: Side, x: f32, y: f32) -> f32 {
        self.surface_depth_in(side, floor_i32(x), floor_i32(y), x, y)
    }

    /// Bounds `(floor, ceiling)` of the surface depth ([`surface_in_cell`] read as pixel
    /// `(x, y)`) at every point within half a pixel of pixel `(x, y)`, the points a walk step
    /// in that pixel reads (see [`bounds_of_neighbourhood`]); floor [`FAR`] where the pixel is
    /// empty (no point read as it is inside). A view without bounds answers `(-∞, ∞)` for a
    /// covered pixel: the walk then computes the surface, as a view with bounds does wherever
    /// the bounds do not settle the step.
    #[inline(always)]
    fn pixel_bounds(&self, side: Side, x: i32, y: i32) -> (f32, f32) {
        if self.depth_at(side, x, y) < FAR {
            (f32::NEG_INFINITY, f32::INFINITY)
        } else {
            (FAR, FAR)
        }
    }

    /// A lower bound of the surface depth ([`surface_in_cell`]) at every point whose own pixel
    /// lies in the pixel rectangle `[x0, x1] × [y0, y1]` (inclusive); [`FAR`] when no such
    /// point can be inside. `-∞` (no bound) for a view without one, or a rectangle too large
    /// to bound cheaply.
    #[inline(always)]
    fn rect_floor(&self, _side: Side, _x0: i32, _y0: i32, _x1: i32, _y1: i32) -> f32 {
        f32::NEG_INFINITY
    }

    /// Eq. (4) on one side, for point `i` already in that side's image space: the pixel is
    /// covered and the point is at or behind the surface (`z >= d`).
    #[inline(always)]
    fn inside_side(&self, side: Side, i: Vec3) -> bool {
        let at = CellAt::of(i.x, i.y);
        inside_in_cell(self.cell(side, at.x0, at.y0), &at, i, |x, y| {
            self.depth_at(side, x, y)
        })
    }
}

impl MapView for BodyMaps {
    #[inline(always)]
    fn header(&self) -> (&BodyFrame, u32, f32) {
        (&self.frame, self.size, self.epsilon_m)
    }
    #[inline(always)]
    fn depth_at(&self, side: Side, x: i32, y: i32) -> f32 {
        BodyMaps::depth_at(self, side, x, y)
    }
    /// Two row reads when the cell lies inside the map, four bounds-checked reads at its border.
    #[inline(always)]
    fn cell(&self, side: Side, x0: i32, y0: i32) -> Cell {
        let s = self.size as i32;
        if x0 >= 0 && y0 >= 0 && x0 < s - 1 && y0 < s - 1 {
            let d = &self.side(side).depth;
            let i = (y0 * s + x0) as usize;
            let (r0, r1) = (&d[i..i + 2], &d[i + s as usize..i + s as usize + 2]);
            [r0[0], r0[1], r1[0], r1[1]]
        } else {
            self.cell_at_border(side, x0, y0)
        }
    }
    #[inline(always)]
    fn normal_at(&self, side: Side, x: i32, y: i32) -> Option<Vec3> {
        BodyMaps::normal_at(self, side, x, y)
    }
}

impl BodyMaps {
    /// [`MapView::cell`] by four bounds-checked reads (cells at the map's border).
    #[inline(never)]
    fn cell_at_border(&self, side: Side, x0: i32, y0: i32) -> Cell {
        [
            self.depth_at(side, x0, y0),
            self.depth_at(side, x0 + 1, y0),
            self.depth_at(side, x0, y0 + 1),
            self.depth_at(side, x0 + 1, y0 + 1),
        ]
    }
}

/// One pixel of a [`PackedMaps`] side: the bilinear cell whose lower-left pixel it is, its
/// [`MapView::pixel_bounds`] and its own encoded normal, in one 32-byte line (aligned, so it
/// never straddles two cache lines).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(32))]
pub struct CellRecord {
    /// `[d00, d10, d01, d11]`, see [`Cell`]; `d00` is this pixel's own depth.
    pub depth: Cell,
    /// [`bounds_of_neighbourhood`] of this pixel, the floor: [`FAR`] where it is empty.
    pub floor: f32,
    /// [`bounds_of_neighbourhood`] of this pixel, the ceiling.
    pub ceiling: f32,
    /// This pixel's encoded normal, as in the normal map (decoded on use by the same
    /// [`decode_normal`], so it answers what [`BodyMaps::normal_at`] does).
    pub normal: [i16; 2],
}

/// The least and the largest covered depth among pixel `(x, y)` and its eight neighbours, or
/// `(FAR, FAR)` when `(x, y)` itself is empty: bounds of the surface that any point within
/// half a pixel of pixel `(x, y)` reads as that pixel. Why: such a point's cell
/// ([`CellAt::of`]) has its lower-left pixel in `x - 1 ..= x`, `y - 1 ..= y`, so all four of
/// its pixels are among the nine; the surface there is the pixel's own depth, or a bilinear
/// blend of four covered depths (between their least and largest, up to rounding, which
/// callers allow for by [`FLOOR_MARGIN`]).
pub fn bounds_of_neighbourhood(depth_at: impl Fn(i32, i32) -> f32, x: i32, y: i32) -> (f32, f32) {
    if depth_at(x, y) >= FAR {
        return (FAR, FAR);
    }
    let (mut lo, mut hi) = (FAR, f32::NEG_INFINITY);
    for dy in -1..=1 {
        for dx in -1..=1 {
            let d = depth_at(x + dx, y + dy);
            if d < FAR {
                lo = lo.min(d);
                hi = hi.max(d);
            }
        }
    }
    (lo, hi)
}

/// Normalised depth by which a segment must be in front of (behind) a floor (ceiling) of
/// [`MapView::pixel_bounds`] or [`MapView::rect_floor`] to be called clear of the surface: far above the rounding of a
/// bilinear blend or an image transform (1e-7), far below any contact tolerance (it is 3 µm on
/// a 0.3 m deep body box).
pub const FLOOR_MARGIN: f32 = 1e-5;

/// Side of the square tiles of [`PackedMaps`]' rectangle bounds, pixels.
pub const FLOOR_TILE: i32 = 8;

/// Most tiles a [`MapView::rect_floor`] query of [`PackedMaps`] reads before it answers "no
/// bound" (a step across a tenth of the map).
const MAX_FLOOR_TILES: i32 = 64;

/// Largest map side that gets a packed view: `(size + 1)² · 32 B` per side (rounded up to
/// whole blocks) is 8x the depth map
/// (268 MiB for both sides at 2048²); larger maps are read through the plain [`BodyMaps`] view
/// (same kernel, same answers).
pub const PACKED_MAX_SIZE: u32 = 2048;

/// Side of the square blocks in which [`PackedMaps`] stores its records, records: a block is
/// 8 × 8 × 32 B = 2 KiB, so a walk down a column (a falling particle's step) stays in one block,
/// and one memory page, for eight pixels instead of leaving the page at every pixel as rows of
/// 32 KiB would.
pub const RECORD_BLOCK: usize = 8;

/// The packed view of a [`BodyMaps`]: per side, one [`CellRecord`] per pixel `(x0, y0)` for
/// `x0, y0 ∈ [-1, size - 1]` (a row and a column of empty pixels below and left of the map, so
/// every point of the map window finds its cell without a bounds branch), stored in
/// [`RECORD_BLOCK`]² blocks. One particle's inside test on a side is one cache line; its
/// contact normal is in the same array.
#[derive(Debug, Clone, PartialEq)]
pub struct PackedMaps {
    frame: BodyFrame,
    size: u32,
    epsilon_m: f32,
    /// `size + 1`, the records per row.
    stride: usize,
    /// Blocks per row of records.
    blocks: usize,
    /// Front and back records: blocks row-major from the one holding `(-1, -1)`, records
    /// row-major within a block.
    records: [Vec<CellRecord>; 2],
    /// Tiles per row of `floors`.
    tiles: usize,
    /// Per side, per [`FLOOR_TILE`]² tile of the map (row-major from pixel `(0, 0)`): the least
    /// [`CellRecord::floor`] of its pixels.
    floors: [Vec<f32>; 2],
}

/// Index in a [`PackedMaps`] side of the record at `(cx, cy) = (x0 + 1, y0 + 1)`.
#[inline(always)]
fn block_index(blocks: usize, cx: usize, cy: usize) -> usize {
    let b = RECORD_BLOCK;
    ((cy / b) * blocks + cx / b) * b * b + (cy % b) * b + cx % b
}

impl PackedMaps {
    /// Builds the packed view of `maps` (both sides, in parallel rows of blocks).
    pub fn new(maps: &BodyMaps) -> PackedMaps {
        use rayon::prelude::*;
        let stride = maps.size as usize + 1;
        let blocks = stride.div_ceil(RECORD_BLOCK);
        let b = RECORD_BLOCK;
        let side = |side: Side| -> Vec<CellRecord> {
            let mut out = vec![
                CellRecord {
                    depth: [FAR; 4],
                    floor: FAR,
                    ceiling: FAR,
                    normal: [0, 0],
                };
                blocks * blocks * b * b
            ];
            let s = maps.size as i32;
            out.par_chunks_mut(blocks * b * b)
                .enumerate()
                .for_each(|(block_row, r)| {
                    for (k, rec) in r.iter_mut().enumerate() {
                        let (block, within) = (k / (b * b), k % (b * b));
                        let cx = block * b + within % b;
                        let cy = block_row * b + within / b;
                        if cx >= stride || cy >= stride {
                            continue;
                        }
                        let (x0, y0) = (cx as i32 - 1, cy as i32 - 1);
                        let normal = if x0 >= 0 && y0 >= 0 && x0 < s && y0 < s {
                            maps.side(side).normal[(y0 * s + x0) as usize]
                        } else {
                            [0, 0]
                        };
                        let (floor, ceiling) =
                            bounds_of_neighbourhood(|x, y| maps.depth_at(side, x, y), x0, y0);
                        *rec = CellRecord {
                            depth: [
                                maps.depth_at(side, x0, y0),
                                maps.depth_at(side, x0 + 1, y0),
                                maps.depth_at(side, x0, y0 + 1),
                                maps.depth_at(side, x0 + 1, y0 + 1),
                            ],
                            floor,
                            ceiling,
                            normal,
                        };
                    }
                });
            out
        };
        let records = [side(Side::Front), side(Side::Back)];
        let size = maps.size as usize;
        let tiles = size.div_ceil(FLOOR_TILE as usize);
        let floors = |recs: &[CellRecord]| -> Vec<f32> {
            let t = FLOOR_TILE as usize;
            let mut out = vec![FAR; tiles * tiles];
            for y in 0..size {
                for x in 0..size {
                    let f = recs[block_index(blocks, x + 1, y + 1)].floor;
                    let k = (y / t) * tiles + x / t;
                    out[k] = out[k].min(f);
                }
            }
            out
        };
        let floors = [floors(&records[0]), floors(&records[1])];
        PackedMaps {
            frame: maps.frame,
            size: maps.size,
            epsilon_m: maps.epsilon_m,
            stride,
            blocks,
            records,
            tiles,
            floors,
        }
    }

    /// Bytes held by the records and tile bounds of both sides.
    pub fn bytes(&self) -> usize {
        2 * self.records[0].len() * std::mem::size_of::<CellRecord>()
            + 2 * self.floors[0].len() * std::mem::size_of::<f32>()
    }

    /// The record of pixel `(x0, y0)`, None outside `[-1, size - 1]²`.
    #[inline(always)]
    fn record(&self, side: Side, x0: i32, y0: i32) -> Option<&CellRecord> {
        let (cx, cy) = (
            x0.wrapping_add(1) as u32 as usize,
            y0.wrapping_add(1) as u32 as usize,
        );
        if cx < self.stride && cy < self.stride {
            Some(&self.records[side as usize][block_index(self.blocks, cx, cy)])
        } else {
            None
        }
    }
}

impl MapView for PackedMaps {
    #[inline(always)]
    fn header(&self) -> (&BodyFrame, u32, f32) {
        (&self.frame, self.size, self.epsilon_m)
    }
    #[inline(always)]
    fn depth_at(&self, side: Side, x: i32, y: i32) -> f32 {
        self.record(side, x, y).map_or(FAR, |r| r.depth[0])
    }
    #[inline(always)]
    fn cell(&self, side: Side, x0: i32, y0: i32) -> Cell {
        self.record(side, x0, y0).map_or([FAR; 4], |r| r.depth)
    }
    /// [`BodyMaps::normal_at`]'s rule on the record: none off the map or where the pixel is
    /// empty and has no encoded normal.
    #[inline(always)]
    fn normal_at(&self, side: Side, x: i32, y: i32) -> Option<Vec3> {
        self.record(side, x, y)
            .filter(|r| !(r.normal == [0, 0] && r.depth[0] >= FAR))
            .map(|r| decode_normal(r.normal))
    }
    #[inline(always)]
    fn pixel_bounds(&self, side: Side, x: i32, y: i32) -> (f32, f32) {
        self.record(side, x, y)
            .map_or((FAR, FAR), |r| (r.floor, r.ceiling))
    }
    /// The least tile bound over the tiles the rectangle (clipped to the map) touches; an empty
    /// clip is [`FAR`] (no point off the map is inside).
    #[inline]
    fn rect_floor(&self, side: Side, x0: i32, y0: i32, x1: i32, y1: i32) -> f32 {
        let last = self.size as i32 - 1;
        let (x0, y0, x1, y1) = (x0.max(0), y0.max(0), x1.min(last), y1.min(last));
        if x0 > x1 || y0 > y1 {
            return FAR;
        }
        let (tx0, ty0, tx1, ty1) = (
            x0 / FLOOR_TILE,
            y0 / FLOOR_TILE,
            x1 / FLOOR_TILE,
            y1 / FLOOR_TILE,
        );
        if (tx1 - tx0 + 1) * (ty1 - ty0 + 1) > MAX_FLOOR_TILES {
            return f32::NEG_INFINITY;
        }
        let floors = &self.floors[side as usize];
        let mut m = FAR;
        for ty in ty0..=ty1 {
            let row = &floors[ty as usize * self.tiles..][..self.tiles];
            for &f in &row[tx0 as usize..=tx1 as usize] {
                m = m.min(f);
            }
        }
        m
    }
}

/// The packed view cached on a [`BodyMaps`]: built on first use (once per bake), dropped by
/// [`BodyMaps::side_mut`]; a clone starts without one (it may be edited), and two maps compare
/// equal whatever their caches hold.
#[derive(Default)]
pub struct PackedCache(std::sync::OnceLock<Option<PackedMaps>>);

impl PackedCache {
    /// The packed view of `maps`, built now if it was not (None above [`PACKED_MAX_SIZE`]).
    pub(crate) fn get(&self, maps: &BodyMaps) -> Option<&PackedMaps> {
        self.0
            .get_or_init(|| (maps.size <= PACKED_MAX_SIZE).then(|| PackedMaps::new(maps)))
            .as_ref()
    }

    /// Drops the cached view (the maps are about to change).
    pub(crate) fn clear(&mut self) {
        self.0 = std::sync::OnceLock::new();
    }
}

impl Clone for PackedCache {
    fn clone(&self) -> PackedCache {
        PackedCache::default()
    }
}

impl PartialEq for PackedCache {
    fn eq(&self, _: &PackedCache) -> bool {
        true
    }
}

impl std::fmt::Debug for PackedCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let state = match self.0.get() {
            None => "not built",
            Some(None) => "too large to pack",
            Some(Some(_)) => "built",
        };
        write!(f, "PackedCache({state})")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integer_floor_matches_libm_floor() {
        let mut xs = vec![
            0.0f32,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            1.5,
            -1.5,
            8_388_607.5,
            -8_388_607.5,
            8_388_608.0,
            -8_388_609.0,
            2.1e9,
            -2.1e9,
            3e9,
            -3e9,
            f32::MAX,
            f32::MIN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            1e-30,
            -1e-30,
        ];
        let mut s = 0x1234_5678u32;
        for _ in 0..100_000 {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            xs.push(f32::from_bits(s));
            xs.push((s as f32 / u32::MAX as f32 - 0.5) * 4096.0);
        }
        for x in xs {
            assert_eq!(floor_i32(x), x.floor() as i32, "{x}");
        }
    }

    /// A 64² map with a bumpy dome, speckled holes and an empty border, both sides.
    fn bumpy() -> BodyMaps {
        use crate::mesh::Aabb;
        let frame = BodyFrame::from_box(&Aabb {
            min: Vec3::new(-0.5, 0.0, -0.5),
            max: Vec3::new(0.5, 1.0, 0.5),
        });
        let n = 64;
        let mut m = BodyMaps::empty(frame, n, 0.0);
        let mut s = 0x2545_f491u32;
        for side in Side::BOTH {
            let d = &mut m.side_mut(side).depth;
            for y in 0..n as usize {
                for x in 0..n as usize {
                    s ^= s << 13;
                    s ^= s >> 17;
                    s ^= s << 5;
                    let (u, v) = (x as f32 / 32.0 - 1.0, y as f32 / 32.0 - 1.0);
                    let r2 = u * u + v * v;
                    if r2 < 0.8 && s % 13 != 0 {
                        d[y * n as usize + x] = 0.2 + 0.5 * r2 + (s % 1000) as f32 * 1e-4;
                    }
                }
            }
        }
        m
    }

    /// The floors are lower bounds of the surface every point near a pixel (for the pixel
    /// floor) or in a rectangle (for the rectangle floor) reads, and FAR only where no such
    /// point can be inside.
    #[test]
    fn floors_bound_the_surface_from_below() {
        let maps = bumpy();
        let packed = PackedMaps::new(&maps);
        let mut s = 0x1357_9bdfu32;
        let mut unit = || {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            s as f32 / u32::MAX as f32
        };
        let mut bounded = 0;
        for _ in 0..200_000 {
            let side = if unit() < 0.5 {
                Side::Front
            } else {
                Side::Back
            };
            let (ix, iy) = ((unit() * 66.0) as i32 - 1, (unit() * 66.0) as i32 - 1);
            // a point within half a pixel of pixel (ix, iy)
            let (x, y) = (
                ix as f32 - 0.5 + 1.999 * unit(),
                iy as f32 - 0.5 + 1.999 * unit(),
            );
            let d = maps.surface_depth_in(side, ix, iy, x, y);
            assert_eq!(d, packed.surface_depth_in(side, ix, iy, x, y));
            let (floor, ceiling) = packed.pixel_bounds(side, ix, iy);
            if d < FAR {
                assert!(
                    d >= floor - FLOOR_MARGIN,
                    "({ix}, {iy}) at ({x}, {y}): {d} < {floor}"
                );
                assert!(
                    d <= ceiling + FLOOR_MARGIN,
                    "({ix}, {iy}) at ({x}, {y}): {d} > {ceiling}"
                );
                bounded += (floor > 0.0 && ceiling < FAR) as usize;
            } else {
                // only an empty pixel reads FAR, and its floor says so
                assert_eq!(floor, FAR, "({ix}, {iy})");
            }
            // a rectangle around the point's own pixel
            let (ox, oy) = (floor_i32(x), floor_i32(y));
            let (w, h) = ((unit() * 20.0) as i32, (unit() * 20.0) as i32);
            let (x0, y0) = (
                ox - (unit() * w as f32) as i32,
                oy - (unit() * h as f32) as i32,
            );
            let rect = packed.rect_floor(side, x0, y0, x0 + w, y0 + h);
            let own = maps.surface_depth(side, x, y);
            if own < FAR {
                assert!(
                    own >= rect - FLOOR_MARGIN,
                    "rect at ({x}, {y}): {own} < {rect}"
                );
            }
            assert_eq!(
                maps.rect_floor(side, x0, y0, x0 + w, y0 + h),
                f32::NEG_INFINITY
            );
        }
        assert!(bounded > 10_000, "only {bounded} informative bounds");
    }

    #[test]
    fn a_record_is_one_aligned_32_byte_line() {
        assert_eq!(std::mem::size_of::<CellRecord>(), 32);
        assert_eq!(std::mem::align_of::<CellRecord>(), 32);
    }
}
