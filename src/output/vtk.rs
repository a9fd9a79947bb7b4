//! VTK output for ParaView: per frame, particles as vertices and bonds as
//! lines (XML PolyData), plus `.pvd` collections that tie the frames to time.

use std::path::{Path, PathBuf};

use anyhow::Context;
use vtkio::model::{Attribute, Attributes, ByteOrder, DataSet, PolyDataPiece, Version, VertexNumbers, Vtk};

use crate::engine::Frame;

pub struct FrameWriter {
    dir: PathBuf,
    written: Vec<(f64, String, String)>,
}

impl FrameWriter {
    pub fn new(dir: &Path) -> anyhow::Result<FrameWriter> {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        Ok(FrameWriter { dir: dir.to_path_buf(), written: Vec::new() })
    }

    pub fn write(&mut self, frame: &Frame) -> anyhow::Result<()> {
        let k = self.written.len();
        let particles = format!("particles_{k:05}.vtp");
        let bonds = format!("bonds_{k:05}.vtp");
        export(particle_piece(frame), &self.dir.join(&particles), "gepdem particles")?;
        export(bond_piece(frame), &self.dir.join(&bonds), "gepdem bonds")?;
        self.written.push((frame.time_s, particles, bonds));
        self.write_collections()
    }

    /// Rewritten after every frame, so an interrupted run still opens in ParaView.
    fn write_collections(&self) -> anyhow::Result<()> {
        for (name, pick) in [("particles.pvd", 0usize), ("bonds.pvd", 1)] {
            let mut s = String::from(
                "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
            );
            for (t, p, b) in &self.written {
                let file = if pick == 0 { p } else { b };
                s.push_str(&format!("    <DataSet timestep=\"{t:.9e}\" group=\"\" part=\"0\" file=\"{file}\"/>\n"));
            }
            s.push_str("  </Collection>\n</VTKFile>\n");
            super::write_atomic(&self.dir.join(name), s.as_bytes())?;
        }
        Ok(())
    }
}

fn export(piece: PolyDataPiece, path: &Path, title: &str) -> anyhow::Result<()> {
    let vtk = Vtk {
        version: Version::new((1, 0)),
        title: title.into(),
        byte_order: ByteOrder::LittleEndian,
        data: DataSet::inline(piece),
        file_path: None,
    };
    vtk.export(path).map_err(|e| anyhow::anyhow!("cannot write VTK file {}: {e}", path.display()))
}

fn xyz(v: &[[f64; 2]]) -> Vec<f64> {
    v.iter().flat_map(|p| [p[0], p[1], 0.0]).collect()
}

fn particle_piece(frame: &Frame) -> PolyDataPiece {
    let n = frame.position_m.len() as u64;
    PolyDataPiece {
        points: xyz(&frame.position_m).into(),
        verts: Some(VertexNumbers::XML { connectivity: (0..n).collect(), offsets: (1..=n).collect() }),
        lines: None,
        polys: None,
        strips: None,
        data: Attributes {
            point: vec![
                Attribute::scalars("radius_m", 1).with_data(frame.radius_m.clone()),
                Attribute::vectors("velocity_m_s").with_data(xyz(&frame.velocity_m_s)),
                Attribute::vectors("force_n").with_data(xyz(&frame.force_n)),
                Attribute::scalars("group", 1).with_data(frame.group.clone()),
                Attribute::scalars("damage", 1).with_data(frame.damage.clone()),
            ],
            cell: vec![],
        },
    }
}

fn bond_piece(frame: &Frame) -> PolyDataPiece {
    let m = frame.bond_pair.len() as u64;
    PolyDataPiece {
        points: xyz(&frame.position_m).into(),
        verts: None,
        lines: Some(VertexNumbers::XML {
            connectivity: frame.bond_pair.iter().flat_map(|p| [p[0] as u64, p[1] as u64]).collect(),
            offsets: (1..=m).map(|k| 2 * k).collect(),
        }),
        polys: None,
        strips: None,
        data: Attributes {
            point: vec![],
            cell: vec![
                Attribute::scalars("state", 1)
                    .with_data(frame.bond_state.iter().map(|&s| s as i32).collect::<Vec<i32>>()),
                Attribute::scalars("normal_stress_pa", 1).with_data(frame.bond_normal_stress_pa.clone()),
            ],
        },
    }
}
