//! Writers. Snapshot files are written whole to a temporary name and
//! renamed (`io::atomic`, which says when they are flushed), so a crash
//! never leaves a half-written snapshot; streamed
//! files (`energy.csv`, `walls.csv`, `bonds_broken.csv`) are appended a
//! whole row at a time and cut back to the checkpoint on resume.

use std::fmt::Write as _;
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

use crate::engine::resources::{EnergyLedger, Resources};
use crate::io::num::Num;
use crate::io::paths::at;

/// Write `bytes` to `path` atomically (see [`crate::io::atomic`]). Kept with
/// a plain `std::io::Result` for the tools that add the path themselves.
pub fn atomic_write(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    crate::io::atomic::write(path, bytes).map_err(|e| e.source)
}

/// Where a stream stood at a checkpoint: its length and the SHA-256 of
/// every byte up to there, so a resume can tell that the file on disk is
/// still the one the checkpoint saw.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct StreamMark {
    pub name: String,
    pub len: u64,
    pub sha256: String,
}

fn hex(d: &[u8]) -> String {
    d.iter().map(|b| format!("{b:02x}")).collect()
}

/// SHA-256 of the first `len` bytes of `path`, if it has that many.
pub fn prefix_hash(path: &Path, len: u64) -> std::io::Result<Option<(Sha256, String)>> {
    use std::io::Read;
    let f = crate::io::paths::open_regular(path).map_err(std::io::Error::other)?;
    if f.metadata()?.len() < len {
        return Ok(None);
    }
    let mut h = Sha256::new();
    let mut r = std::io::BufReader::new(f).take(len);
    let mut buf = vec![0u8; 1 << 16];
    let mut n = 0u64;
    loop {
        let k = r.read(&mut buf)?;
        if k == 0 {
            break;
        }
        h.update(&buf[..k]);
        n += k as u64;
    }
    if n < len {
        return Ok(None);
    }
    let d = hex(&h.clone().finalize());
    Ok(Some((h, d)))
}

/// A streamed CSV: header written once, rows appended, flushed on demand.
/// Every error names the file.
pub struct Stream {
    pub path: PathBuf,
    w: BufWriter<File>,
    hash: Sha256,
    written: u64,
}

impl Stream {
    /// Create (truncating) with a header line.
    pub fn create(path: PathBuf, header: &str) -> std::io::Result<Stream> {
        let f = File::create(&path).map_err(at("creating", &path))?;
        let mut s = Stream {
            w: BufWriter::new(f),
            path,
            hash: Sha256::new(),
            written: 0,
        };
        s.row(header)?;
        Ok(s)
    }
    /// Reopen for appending after cutting the file back to `mark.len` bytes
    /// (resume). The bytes kept must be the ones the checkpoint saw.
    pub fn resume(path: PathBuf, mark: &StreamMark) -> std::io::Result<Stream> {
        let wrong = || {
            std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                format!(
                    "{}: does not begin with the {} bytes the checkpoint recorded; it was changed after the checkpoint",
                    path.display(),
                    mark.len
                ),
            )
        };
        let (hash, digest) = prefix_hash(&path, mark.len)
            .map_err(at("reading", &path))?
            .ok_or_else(wrong)?;
        if digest != mark.sha256 {
            return Err(wrong());
        }
        let f = OpenOptions::new()
            .write(true)
            .open(&path)
            .map_err(at("opening", &path))?;
        f.set_len(mark.len).map_err(at("truncating", &path))?;
        drop(f);
        let f = OpenOptions::new()
            .append(true)
            .open(&path)
            .map_err(at("opening", &path))?;
        Ok(Stream {
            w: BufWriter::new(f),
            path,
            hash,
            written: mark.len,
        })
    }
    pub fn row(&mut self, line: &str) -> std::io::Result<()> {
        self.hash.update(line.as_bytes());
        self.hash.update(b"\n");
        self.written += line.len() as u64 + 1;
        let path = &self.path;
        self.w
            .write_all(line.as_bytes())
            .and_then(|()| self.w.write_all(b"\n"))
            .map_err(at("writing", path))
    }
    /// Flush and return the file length (for checkpoints).
    pub fn flush(&mut self) -> std::io::Result<u64> {
        self.w.flush().map_err(at("writing", &self.path))?;
        // A checkpoint records this length: the rows must be on disk before
        // it is, by the checkpoint's own flush of the file system or here.
        if !crate::io::atomic::stream_flush_deferred() {
            self.w
                .get_ref()
                .sync_data()
                .map_err(at("writing", &self.path))?;
        }
        Ok(self.written)
    }
    /// Bytes written so far (on disk after `flush`).
    pub fn len(&self) -> u64 {
        self.written
    }
    pub fn is_empty(&self) -> bool {
        self.written == 0
    }
    /// Length and prefix hash of what has been written (call after `flush`).
    pub fn mark(&self) -> StreamMark {
        StreamMark {
            name: self
                .path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default(),
            len: self.written,
            sha256: hex(&self.hash.clone().finalize()),
        }
    }
    pub fn sync(&mut self) -> std::io::Result<()> {
        let path = &self.path;
        self.w.flush().map_err(at("writing", path))?;
        if crate::io::atomic::stream_flush_deferred() {
            return Ok(());
        }
        self.w.get_ref().sync_data().map_err(at("writing", path))
    }
}

/// Column header of `energy.csv`.
pub fn energy_header() -> String {
    let mut s = String::from("time,step");
    for (name, _) in EnergyLedger::default().columns() {
        s.push(',');
        s.push_str(name);
    }
    s
}

pub fn energy_row(time: f64, step: u64, l: &EnergyLedger) -> String {
    let mut s = format!("{},{step}", Num(time));
    for (_, v) in l.columns() {
        let _ = write!(s, ",{}", Num(v));
    }
    s
}

/// Extra per-particle columns that later stages fill in.
#[derive(Debug, Default, Clone)]
pub struct ParticleExtras<'a> {
    /// Intact bonds per slot.
    pub bonds: Option<&'a [u32]>,
    /// Fragment label per slot.
    pub fragment: Option<&'a [u64]>,
}

/// `particles.csv` text: one row per particle in id order. Numbers are
/// shortest round-trip ([`Num`]), so files compare bit for bit.
pub fn particles_csv(res: &Resources, extra: &ParticleExtras) -> String {
    // A row of shortest round-trip numbers is up to ~300 bytes: reserving
    // that once avoids a doubling that would briefly hold 1.5× the text.
    let mut v = Vec::with_capacity(res.state.len() * 300 + 200);
    write_particles_csv(&mut v, res, extra).expect("writing to memory");
    String::from_utf8(v).expect("the rows are UTF-8")
}

/// [`particles_csv`] written straight to `w` (a file: the final state of a
/// large scene is never held as text).
pub fn write_particles_csv(
    w: &mut impl std::io::Write,
    res: &Resources,
    extra: &ParticleExtras,
) -> std::io::Result<()> {
    let st = &res.state;
    w.write_all(
        b"id,x,y,z,vx,vy,vz,wx,wy,wz,radius,mass,material,body,projectile,bonds,fragment\n",
    )?;
    for k in st.id_order() {
        let d = &st.dy[k];
        write!(
            w,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},",
            st.id[k],
            Num(d.pos.x),
            Num(d.pos.y),
            Num(d.pos.z),
            Num(d.vel.x),
            Num(d.vel.y),
            Num(d.vel.z),
            Num(d.omega.x),
            Num(d.omega.y),
            Num(d.omega.z),
            Num(st.radius[k]),
            Num(st.mass[k]),
            res.params.materials.names[st.material[k] as usize],
        )?;
        if st.body[k] == u32::MAX {
            w.write_all(b"-1,")?;
        } else {
            write!(w, "{},", st.body[k])?;
        }
        w.write_all(if st.projectile[k] { b"1," } else { b"0," })?;
        match extra.bonds {
            Some(b) => write!(w, "{},", b[k])?,
            None => w.write_all(b"0,")?,
        }
        match extra.fragment {
            Some(f) => writeln!(w, "{}", f[k])?,
            None => w.write_all(b"-1\n")?,
        }
    }
    Ok(())
}

/// The bonds in the order of their particles' ids (lower id first), and
/// each one's (lower, higher) id: the bond table's own order is by rank,
/// which is id order only when the scene is not sorted in space.
pub fn bonds_by_id(res: &Resources) -> Vec<(usize, u64, u64)> {
    let b = &res.bonds.table;
    let st = &res.state;
    let mut rows: Vec<(usize, u64, u64)> = (0..b.len())
        .map(|k| {
            let (x, y) = (st.id[b.i[k] as usize], st.id[b.j[k] as usize]);
            (k, x.min(y), x.max(y))
        })
        .collect();
    if !st.in_id_order() {
        rows.sort_unstable_by_key(|r| (r.1, r.2));
    }
    rows
}

/// `bonds.csv` text: one row per bond, by the ids of its particles.
pub fn bonds_csv(res: &Resources) -> String {
    let b = &res.bonds.table;
    let mut s = String::with_capacity(b.len() * 160 + 100);
    s.push_str("a,b,z,rho0,youngs,area,damping,limit_kind,limit,strain,intact\n");
    for (k, id_a, id_b) in bonds_by_id(res) {
        let (kind, v) = match b.limit[k] {
            crate::engine::components::TensileLimit::Strain(v) => ("strain", v),
            crate::engine::components::TensileLimit::Stress(v) => ("stress", v),
        };
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{kind},{},{},{}",
            id_a,
            id_b,
            Num(b.z[k]),
            Num(b.rho0[k]),
            Num(b.youngs[k]),
            Num(b.area[k]),
            Num(b.damping[k]),
            Num(v),
            Num(b.strain[k]),
            b.intact[k] as u8
        );
    }
    s
}

/// The current particles and bonds as a body file (RON): a built target
/// that other scenes load with `source: File(..)`. Particle ids are kept, so
/// bonds refer to them directly.
pub fn body_file_text(world: &hecs::World, res: &Resources, name: &str) -> String {
    use crate::scene::body_file::{BodyBond, BodyFile, BodyParticle};
    let st = &res.state;
    let m = &res.params.materials;
    let particles = st
        .id_order()
        .filter(|&k| !st.projectile[k])
        .map(|k| BodyParticle {
            id: st.id[k],
            position: st.dy[k].pos,
            radius: st.radius[k],
            material: Some(m.names[st.material[k] as usize].clone()),
            mass: Some(st.mass[k]),
            velocity: st.dy[k].vel,
            angular_velocity: st.dy[k].omega,
        })
        .collect();
    let _ = world;
    let b = &res.bonds.table;
    let bonds = bonds_by_id(res)
        .into_iter()
        .map(|(k, a, c)| BodyBond {
            a,
            b: c,
            z: b.z[k],
            rho0: b.rho0[k],
            youngs: b.youngs[k],
            area: b.area[k],
            damping: b.damping[k],
            limit: b.limit[k],
            repulsive: b.repulsive[k],
            intact: b.intact[k],
        })
        .collect();
    let body = BodyFile {
        name: name
            .trim_end_matches(".body.ron")
            .trim_end_matches(".ron")
            .to_string(),
        provenance: format!(
            "written by sinter {} (git {}) at step {}, t = {} s",
            env!("CARGO_PKG_VERSION"),
            crate::io::summary::GIT_COMMIT,
            res.clock.step,
            Num(res.clock.time)
        ),
        include: Vec::new(),
        particles,
        bonds,
    };
    let cfg = ron::ser::PrettyConfig::new()
        .depth_limit(3)
        .struct_names(true);
    ron::ser::to_string_pretty(&body, cfg).expect("a body file serialises")
}

/// `fragments.csv` text: one row per target fragment, largest first.
pub fn fragments_csv(list: &[crate::analysis::Fragment]) -> String {
    let mut s = String::from("fragment,particles,mass,mass_fraction,x,y,z,vx,vy,vz\n");
    for f in list {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{}",
            f.label,
            f.count,
            Num(f.mass),
            Num(f.mass_fraction),
            Num(f.com[0]),
            Num(f.com[1]),
            Num(f.com[2]),
            Num(f.velocity[0]),
            Num(f.velocity[1]),
            Num(f.velocity[2])
        );
    }
    s
}
