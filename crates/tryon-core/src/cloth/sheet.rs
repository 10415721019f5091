//! The built-in `sheet:N` garment: a square cloth above the body that covers it (the paper's
//! bunny scene is `sheet:2400`).

use super::Cloth;
use crate::mesh::Aabb;
use crate::params::SimParams;
use glam::Vec3;

/// Side of the square sheet over `body`, metres: 1.5 × the larger horizontal extent of its
/// ε-offset box.
pub fn sheet_side_m(body: &Aabb, params: &SimParams) -> f32 {
    let size = body.padded(params.epsilon_m).size();
    1.5 * size.x.max(size.z).max(1e-3)
}

/// The particle count of a sheet over `body` whose particles lie `spacing_m` metres apart (the
/// viewer's spacing slider on `sheet:N`).
pub fn sheet_particles_for_spacing(body: &Aabb, spacing_m: f32, params: &SimParams) -> usize {
    let g = (sheet_side_m(body, params) / spacing_m.max(1e-4)).round() as usize + 1;
    g.max(2) * g.max(2)
}

/// A square sheet of about `particles` particles, horizontal, centred over `body` and a little
/// above the top of its ε-offset surface (`params.epsilon_m`), of side 1.5 × its larger
/// horizontal extent so that it covers it.
pub fn sheet_cloth(body: &Aabb, particles: usize, params: &SimParams) -> Cloth {
    let side = sheet_side_m(body, params);
    let body = &body.padded(params.epsilon_m);
    let g = ((particles as f64).sqrt().round() as usize).max(2);
    let size = body.size();
    let spacing = side / (g - 1) as f32;
    let c = body.center();
    let y = body.max.y + 0.02 * size.y.max(0.05) + spacing;
    let mut pos = Vec::with_capacity(g * g);
    let mut uvs = Vec::with_capacity(g * g);
    for r in 0..g {
        for k in 0..g {
            let (u, v) = (k as f32 * spacing, r as f32 * spacing);
            pos.push(Vec3::new(c.x - 0.5 * side + u, y, c.z - 0.5 * side + v));
            uvs.push([u, v]);
        }
    }
    let mut tris = Vec::with_capacity(2 * (g - 1) * (g - 1));
    for r in 0..g - 1 {
        for k in 0..g - 1 {
            let i = (r * g + k) as u32;
            let (a, b, cc, d) = (i, i + 1, i + g as u32, i + g as u32 + 1);
            // alternate diagonals so the sheet has no preferred shear direction;
            // counter-clockwise seen from +y (the right side faces up)
            if (r + k) % 2 == 0 {
                tris.push([a, cc, b]);
                tris.push([b, cc, d]);
            } else {
                tris.push([a, cc, d]);
                tris.push([a, d, b]);
            }
        }
    }
    let mut cloth = Cloth::from_mesh(pos, tris, params.density_kg_per_m2);
    cloth.uvs = uvs;
    cloth
}
