//! The checkpoint of a sweep's cell in progress (`phcf sweep`, `DIR/.phcf-work/checkpoint.bin`):
//! the cell number (u64, little-endian), then the cell's accumulator as
//! [`encode_accumulator`] writes it. A resumed sweep continues that cell from it, and ignores
//! the checkpoint of another cell.

use crate::{Accumulator, CodecError, decode_accumulator, encode_accumulator};

/// The checkpoint of cell `cell` at `acc`.
pub fn encode_cell_checkpoint(cell: u32, acc: &Accumulator) -> Vec<u8> {
    let mut bytes = u64::from(cell).to_le_bytes().to_vec();
    bytes.extend(encode_accumulator(acc));
    bytes
}

/// The accumulator of a checkpoint of [`encode_cell_checkpoint`] if it is of cell `cell`
/// (None for another cell, or fewer than 8 bytes); an error when the accumulator is damaged.
pub fn decode_cell_checkpoint(bytes: &[u8], cell: u32) -> Result<Option<Accumulator>, CodecError> {
    match bytes.split_first_chunk::<8>() {
        Some((head, rest)) if u64::from_le_bytes(*head) == u64::from(cell) => {
            decode_accumulator(rest).map(|(acc, _)| Some(acc))
        }
        _ => Ok(None),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Ensemble, Predictions, simulate_block};
    use phcf_core::{Control, Model, TimeGrid};

    #[test]
    fn a_cell_checkpoint_comes_back_for_its_cell_only() {
        let model = Model::new(5, 30.0, 0.8, 0.5, 1.0, Control::open_loop(0.5, 1.0).unwrap());
        let grid = TimeGrid::new(0.01, 1.0, 0.1).unwrap();
        let ens = Ensemble::new(model.unwrap(), grid, 3, 100).unwrap().with_stationary_from(0.5);
        let p = Predictions::new(&ens);
        let (block, _) = simulate_block(&ens, &p, 1, &|_| {});
        let bytes = encode_cell_checkpoint(7, &block);
        assert_eq!(bytes[..8], 7u64.to_le_bytes());
        assert_eq!(decode_cell_checkpoint(&bytes, 7).unwrap(), Some(block));
        assert_eq!(decode_cell_checkpoint(&bytes, 6).unwrap(), None);
        assert_eq!(decode_cell_checkpoint(&bytes[..5], 7).unwrap(), None);
        assert!(decode_cell_checkpoint(&bytes[..bytes.len() / 2], 7).is_err());
    }
}
