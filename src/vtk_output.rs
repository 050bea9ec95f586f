//! VTK snapshots (being written).
use std::path::Path;

use crate::resources::Resources;

pub fn write_snapshot(_dir: &Path, _res: &Resources, _index: u64) -> std::io::Result<()> {
    Ok(())
}
