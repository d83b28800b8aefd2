//! MAT v5 export, read back with the `matfile` crate: values bit-exact.
#![allow(clippy::unwrap_used)]

use softpid::experiment::{Channel, Dataset, to_mat_bytes, write_mat};

fn doubles(f: &matfile::MatFile, name: &str) -> (Vec<usize>, Vec<f64>) {
    let a = f
        .find_by_name(name)
        .unwrap_or_else(|| panic!("no variable {name}"));
    match a.data() {
        matfile::NumericData::Double { real, imag: None } => (a.size().clone(), real.clone()),
        other => panic!("{name}: {other:?}"),
    }
}

fn sample() -> Dataset {
    let n = 37;
    let u: Vec<f64> = (0..n)
        .map(|k| if k % 3 == 0 { 25.0 } else { 30.0 })
        .collect();
    let y: Vec<f64> = (0..n).map(|k| (k as f64 * 0.37).sin() / 3.0).collect();
    let mut d = Dataset::new(0.01, u, y).unwrap();
    for (j, name) in ["q1", "q2", "q10"].iter().enumerate() {
        d.channels.push(Channel {
            name: name.to_string(),
            values: (0..n)
                .map(|k| (j * 100 + k) as f64 * 1e-3 - 1e-300)
                .collect(),
        });
    }
    d.warmup = 5;
    d.meta.seed = Some(u64::MAX);
    d.meta.finger = Some("somo-finger".into());
    d.meta.design = Some("random binary (seed 1)".into());
    d
}

#[test]
fn mat_file_reads_back_bit_exact() {
    let d = sample();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("d.mat");
    write_mat(&d, &path).unwrap();
    let f = matfile::MatFile::parse(std::fs::File::open(&path).unwrap()).unwrap();
    for (name, col) in [("t", &d.t), ("u", &d.u), ("y", &d.y)] {
        let (size, v) = doubles(&f, name);
        assert_eq!(size, vec![d.len(), 1], "{name}");
        assert_eq!(
            v.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            col.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
        );
    }
    assert_eq!(doubles(&f, "ts"), (vec![1, 1], vec![0.01]));
    assert_eq!(doubles(&f, "warmup"), (vec![1, 1], vec![5.0]));
    let (size, ch) = doubles(&f, "channels");
    assert_eq!(size, vec![d.len(), 3]);
    let expected: Vec<f64> = d.channels.iter().flat_map(|c| c.values.clone()).collect();
    assert_eq!(
        ch.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
        expected.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
    );
    let seed = f.find_by_name("seed").unwrap();
    assert!(
        matches!(seed.data(), matfile::NumericData::UInt64 { real, .. } if real == &vec![u64::MAX])
    );
}

#[test]
fn mat_file_without_channels_has_an_empty_channel_matrix() {
    let d = Dataset::new(0.5, vec![1.0, 2.0], vec![3.0, 4.0]).unwrap();
    let f = matfile::MatFile::parse(&to_mat_bytes(&d)[..]).unwrap();
    assert_eq!(doubles(&f, "channels"), (vec![2, 0], vec![]));
    assert_eq!(doubles(&f, "y"), (vec![2, 1], vec![3.0, 4.0]));
}

#[test]
fn mat_header_is_level_5_little_endian_and_elements_are_aligned() {
    let b = to_mat_bytes(&sample());
    assert!(b.starts_with(b"MATLAB 5.0 MAT-file"));
    assert_eq!(&b[124..128], &[0x00, 0x01, b'I', b'M']);
    assert_eq!(b.len() % 8, 0);
    // Walk the top-level elements: each is miMATRIX (14) and sizes add up to the file.
    let mut pos = 128;
    let mut count = 0;
    while pos < b.len() {
        let ty = u32::from_le_bytes(b[pos..pos + 4].try_into().unwrap());
        let len = u32::from_le_bytes(b[pos + 4..pos + 8].try_into().unwrap()) as usize;
        assert_eq!(ty, 14);
        assert_eq!(len % 8, 0);
        pos += 8 + len;
        count += 1;
    }
    assert_eq!(pos, b.len());
    assert_eq!(
        count, 10,
        "t u y ts warmup channels channel_names seed finger design"
    );
}

#[test]
fn same_dataset_gives_the_same_bytes() {
    assert_eq!(to_mat_bytes(&sample()), to_mat_bytes(&sample()));
}
