//! MAT-file (level 5, uncompressed, little-endian) export of a dataset, for MATLAB `load`.
//!
//! Layout (MathWorks "MAT-File Format", level 5): a 128-byte header (116 bytes of text, an
//! 8-byte zero subsystem offset, version 0x0100, endian indicator `IM`), then one `miMATRIX`
//! element per variable, each holding array flags (`miUINT32`), dimensions (`miINT32`), the
//! name (`miINT8`) and the real part, every sub-element padded to 8 bytes. Variables:
//!
//! | name | class | size | content |
//! |---|---|---|---|
//! | `t` | double | N×1 | sample times, s |
//! | `u` | double | N×1 | input, held on [t_k, t_{k+1}) |
//! | `y` | double | N×1 | ΔR, cm |
//! | `ts` | double | 1×1 | sample time, s |
//! | `warmup` | double | 1×1 | number of leading warm-up rows |
//! | `channels` | double | N×m | extra channels, one column each (N×0 when none) |
//! | `channel_names` | char | m×L | their names, space-padded rows |
//! | `seed` | uint64 | 1×1 | only when known |
//! | `finger`, `design`, `source`, `plant`, `partial` | char | 1×L | metadata, when known |
//!
//! The file carries no creation date, so the same dataset always gives the same bytes.

use std::path::Path;

use super::csv_io::write_atomic;
use super::dataset::{Dataset, DatasetError};

const MI_INT8: u32 = 1;
const MI_UINT16: u32 = 4;
const MI_INT32: u32 = 5;
const MI_UINT32: u32 = 6;
const MI_DOUBLE: u32 = 9;
const MI_UINT64: u32 = 13;
const MI_MATRIX: u32 = 14;
const MX_CHAR_CLASS: u32 = 4;
const MX_DOUBLE_CLASS: u32 = 6;
const MX_UINT64_CLASS: u32 = 15;

fn pad8(buf: &mut Vec<u8>) {
    while !buf.len().is_multiple_of(8) {
        buf.push(0);
    }
}

fn element(buf: &mut Vec<u8>, ty: u32, data: &[u8]) {
    buf.extend_from_slice(&ty.to_le_bytes());
    buf.extend_from_slice(&(data.len() as u32).to_le_bytes());
    buf.extend_from_slice(data);
    pad8(buf);
}

/// One `miMATRIX` element: `class`, `dims` (column-major data), `name`, data of type `ty`.
fn matrix(out: &mut Vec<u8>, name: &str, class: u32, dims: [usize; 2], ty: u32, data: &[u8]) {
    let mut body = Vec::with_capacity(64 + data.len());
    let mut flags = Vec::with_capacity(8);
    flags.extend_from_slice(&class.to_le_bytes());
    flags.extend_from_slice(&0u32.to_le_bytes());
    element(&mut body, MI_UINT32, &flags);
    let mut d = Vec::with_capacity(8);
    for n in dims {
        d.extend_from_slice(&(n as i32).to_le_bytes());
    }
    element(&mut body, MI_INT32, &d);
    element(&mut body, MI_INT8, name.as_bytes());
    element(&mut body, ty, data);
    element(out, MI_MATRIX, &body);
}

fn doubles(
    out: &mut Vec<u8>,
    name: &str,
    rows: usize,
    cols: usize,
    values: impl Iterator<Item = f64>,
) {
    let data: Vec<u8> = values.flat_map(f64::to_le_bytes).collect();
    matrix(out, name, MX_DOUBLE_CLASS, [rows, cols], MI_DOUBLE, &data);
}

/// A char matrix of `rows` (space-padded to equal length), stored as UTF-16 code units.
fn chars(out: &mut Vec<u8>, name: &str, rows: &[&str]) {
    let units: Vec<Vec<u16>> = rows.iter().map(|r| r.encode_utf16().collect()).collect();
    let width = units.iter().map(Vec::len).max().unwrap_or(0);
    let mut data = Vec::with_capacity(2 * width * rows.len());
    for j in 0..width {
        for r in &units {
            let c = r.get(j).copied().unwrap_or(u16::from(b' '));
            data.extend_from_slice(&c.to_le_bytes());
        }
    }
    matrix(
        out,
        name,
        MX_CHAR_CLASS,
        [rows.len(), width],
        MI_UINT16,
        &data,
    );
}

/// The bytes of the MAT-file for `d` (see the module docs).
pub fn to_mat_bytes(d: &Dataset) -> Vec<u8> {
    let n = d.len();
    let m = d.channels.len();
    let mut out = Vec::with_capacity(128 + 8 * n * (3 + m) + 1024);
    let mut text =
        b"MATLAB 5.0 MAT-file, Platform: softpid, dataset t u y ts warmup channels".to_vec();
    text.resize(116, b' ');
    out.extend_from_slice(&text);
    out.extend_from_slice(&[0u8; 8]);
    out.extend_from_slice(&0x0100u16.to_le_bytes());
    out.extend_from_slice(b"IM");

    doubles(&mut out, "t", n, 1, d.t.iter().copied());
    doubles(&mut out, "u", n, 1, d.u.iter().copied());
    doubles(&mut out, "y", n, 1, d.y.iter().copied());
    doubles(&mut out, "ts", 1, 1, std::iter::once(d.ts));
    doubles(&mut out, "warmup", 1, 1, std::iter::once(d.warmup as f64));
    doubles(
        &mut out,
        "channels",
        n,
        m,
        d.channels.iter().flat_map(|c| c.values.iter().copied()),
    );
    let names: Vec<&str> = d.channels.iter().map(|c| c.name.as_str()).collect();
    chars(&mut out, "channel_names", &names);
    if let Some(seed) = d.meta.seed {
        matrix(
            &mut out,
            "seed",
            MX_UINT64_CLASS,
            [1, 1],
            MI_UINT64,
            &seed.to_le_bytes(),
        );
    }
    for (name, value) in [
        ("finger", d.meta.finger.as_deref()),
        ("design", d.meta.design.as_deref()),
        ("plant", d.meta.plant.as_deref()),
        ("partial", d.meta.partial.as_deref()),
        (
            "source",
            Some(d.meta.source.as_str()).filter(|s| !s.is_empty()),
        ),
    ] {
        if let Some(v) = value {
            chars(&mut out, name, &[v]);
        }
    }
    out
}

/// Write `d` as a MAT-file (level 5) that MATLAB's `load` reads; validated first, written
/// through a temporary file and a rename like [`super::write_csv`].
pub fn write_mat(d: &Dataset, path: &Path) -> Result<(), DatasetError> {
    let name = path.display().to_string();
    d.validate().map_err(|e| DatasetError::File {
        file: name.clone(),
        msg: format!("not written: {e}"),
    })?;
    // Element sizes are u32: refuse what would overflow (≈ 4 GB of doubles).
    let bytes = 8 * d.len() * d.channels.len().max(1);
    if bytes > u32::MAX as usize - 1024 {
        return Err(DatasetError::File {
            file: name,
            msg: "not written: the dataset is too large for a level-5 MAT-file variable"
                .to_string(),
        });
    }
    write_atomic(path, &to_mat_bytes(d))
}
