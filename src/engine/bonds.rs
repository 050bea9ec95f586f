//! The dense bond table, built from the `Bond` entities whenever the bond
//! set or the particle set changes (bonds are entities; this is their
//! per-run working copy, in pair-key order).

use crate::engine::components::Bond;
use crate::engine::resources::{BondTable, Incidence, Resources, pair_key};

/// Rebuild `res.bonds.table` from the world. Bonds whose particles no longer exist are skipped.
pub fn refresh(world: &hecs::World, res: &mut Resources) {
    let st = &res.state;
    let mut rows: Vec<(u64, hecs::Entity, Bond, usize, usize)> = world
        .query::<(hecs::Entity, &Bond)>()
        .iter()
        .filter_map(|(e, b)| {
            let (i, j) = (st.slot_of_id(b.id_a.0)?, st.slot_of_id(b.id_b.0)?);
            let (i, j) = if i < j { (i, j) } else { (j, i) };
            // By rank, as the contact pairs are, so a bond and its contact share a key.
            Some((pair_key(st.rank[i], st.rank[j]), e, b.clone(), i, j))
        })
        .collect();
    rows.sort_by_key(|r| r.0);
    let m = &res.params.materials;
    let mut t = BondTable {
        generation: res.bonds.table.generation + 1,
        ..Default::default()
    };
    for (key, e, b, i, j) in rows {
        let (mi, mj) = (st.mass[i], st.mass[j]);
        let mat = m.pair_index(st.material[i], st.material[j]);
        t.entity.push(e);
        t.key.push(key);
        t.i.push(i as u32);
        t.j.push(j as u32);
        t.z.push(b.z);
        t.rho0.push(b.rho0);
        t.youngs.push(b.youngs);
        t.area.push(b.area);
        t.damping.push(b.damping);
        t.limit.push(b.limit);
        t.repulsive.push(b.repulsive);
        t.intact.push(b.intact);
        t.mat.push(mat as u32);
        t.c_n.push(m.by_index(mat).c_n(mi * mj / (mi + mj)));
        t.strain.push(0.0);
        t.force.push(0.0);
        t.tensile_break.push(false);
    }
    if res.params.parallel {
        t.incidence = Incidence::build(st.len(), &t.i, &t.j);
    }
    res.bonds.table = t;
}

/// Intact bonds per particle slot.
pub fn counts(res: &Resources) -> Vec<u32> {
    let mut c = vec![0u32; res.state.len()];
    for k in 0..res.bonds.table.len() {
        if res.bonds.table.intact[k] {
            c[res.bonds.table.i[k] as usize] += 1;
            c[res.bonds.table.j[k] as usize] += 1;
        }
    }
    c
}
