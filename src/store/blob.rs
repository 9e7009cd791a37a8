//! Numeric arrays as little-endian BLOBs.

pub fn f64s_to_f32_blob(values: &[f64]) -> Vec<u8> {
    values
        .iter()
        .flat_map(|&v| (v as f32).to_le_bytes())
        .collect()
}

pub fn f32_blob_to_f64s(blob: &[u8]) -> Option<Vec<f64>> {
    blob.len().is_multiple_of(4).then(|| {
        blob.chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]) as f64)
            .collect()
    })
}

pub fn f64s_to_blob(values: &[f64]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

pub fn blob_to_f64s(blob: &[u8]) -> Option<Vec<f64>> {
    blob.len().is_multiple_of(8).then(|| {
        blob.chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8-byte chunk")))
            .collect()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips() {
        let v = vec![1.5, -2.25, 1e-3, 12345.678];
        assert_eq!(blob_to_f64s(&f64s_to_blob(&v)).unwrap(), v);
        let w = f32_blob_to_f64s(&f64s_to_f32_blob(&v)).unwrap();
        assert!(v
            .iter()
            .zip(&w)
            .all(|(a, b)| (a - b).abs() <= a.abs() * 1e-7));
        assert!(blob_to_f64s(&[0; 7]).is_none());
    }
}
