//! The ground plane under the body: a horizontal floor at the lowest point of the ε-offset body
//! (the soles), so a garment that slides off or hangs past the feet lies on the floor instead of
//! falling forever. Same response as the body (Eq. 5 with the floor's normal +Y).

use super::response::respond;
use super::CollisionStats;
use crate::cloth::Cloth;
use crate::params::SimParams;
use glam::Vec3;

/// Moves every particle not in `skip` that is below `floor_y_m` back onto the floor and applies
/// the Eq. (5) response to its velocity; marks it in contact.
pub fn collide_ground(
    p: &SimParams,
    c: &mut Cloth,
    skip: &[bool],
    floor_y_m: f32,
) -> CollisionStats {
    let mut stats = CollisionStats::default();
    for (i, &s) in skip.iter().enumerate().take(c.pos.len()) {
        if s || c.pos[i].y >= floor_y_m {
            continue;
        }
        c.pos[i].y = floor_y_m;
        c.vel[i] = respond(c.vel[i], Vec3::Y, p.friction, p.restitution);
        c.in_contact[i] = true;
        stats.contacts += 1;
    }
    stats
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn particles_below_the_floor_land_on_it_and_stop_falling() {
        let mut c = Cloth::from_mesh(
            vec![
                Vec3::new(0.0, -0.1, 0.0),
                Vec3::new(1.0, 0.5, 0.0),
                Vec3::ZERO,
            ],
            vec![[0, 1, 2]],
            1.0,
        );
        c.vel = vec![Vec3::new(1.0, -2.0, 0.0); 3];
        let p = SimParams {
            friction: 0.5,
            restitution: 0.0,
            ..SimParams::default()
        };
        let s = collide_ground(&p, &mut c, &[false, false, true], 0.0);
        assert_eq!(s.contacts, 1);
        assert_eq!(c.pos[0].y, 0.0);
        assert_eq!(c.vel[0], Vec3::new(0.5, 0.0, 0.0));
        assert!(c.in_contact[0] && !c.in_contact[1]);
        // above the floor, or skipped: untouched
        assert_eq!(c.pos[1].y, 0.5);
        assert_eq!(c.vel[2], Vec3::new(1.0, -2.0, 0.0));
    }
}
