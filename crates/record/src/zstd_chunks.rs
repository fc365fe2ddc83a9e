//! zstd chunk decompression for the `mcap` crate's streaming reader.
//!
//! Why not the `mcap` crate's own zstd support: it turns on the `zstd` crate's default
//! features, the decoders of the legacy formats (v0.1–v0.7) and the dictionary builder, which
//! are about half of libzstd's C code, and every build, the launcher's included, compiled them
//! (BENCHMARKS.md § Build). A recording is written by this program, in the current format and
//! without a dictionary, so the reader registers this decompressor instead: zstd's streaming
//! decoder on the same libzstd the writer compresses with.
//!
//! Invariant: between chunks the decoder is reset, so a damaged chunk cannot leave state
//! behind for the next one; the reader checks each chunk's CRC over the decompressed bytes.

use mcap::sans_io::decompressor::{DecompressResult, Decompressor};
use mcap::sans_io::{LinearReader, LinearReaderOptions};
use mcap::{McapError, McapResult};

/// MCAP's name for the compression.
const NAME: &str = "zstd";

/// The `"zstd"` [`Decompressor`]; zstd's context is made on the first chunk.
#[derive(Default)]
pub struct ZstdChunks {
    decoder: Option<zstd::stream::raw::Decoder<'static>>,
    /// zstd's hint of how many input bytes it wants next (0: any amount).
    hint: usize,
}

fn failed(e: std::io::Error) -> McapError {
    McapError::DecompressionError(e.to_string())
}

impl Decompressor for ZstdChunks {
    fn next_read_size(&self) -> usize {
        self.hint
    }

    fn decompress(&mut self, src: &[u8], dst: &mut [u8]) -> McapResult<DecompressResult> {
        use zstd::stream::raw::Operation;
        let decoder = match &mut self.decoder {
            Some(d) => d,
            slot => slot.insert(zstd::stream::raw::Decoder::new().map_err(failed)?),
        };
        let status = decoder.run_on_buffers(src, dst).map_err(failed)?;
        self.hint = status.remaining;
        Ok(DecompressResult {
            consumed: status.bytes_read,
            wrote: status.bytes_written,
        })
    }

    fn reset(&mut self) -> McapResult<()> {
        use zstd::stream::raw::Operation;
        self.hint = 0;
        match &mut self.decoder {
            Some(d) => d.reinit().map_err(failed),
            None => Ok(()),
        }
    }

    fn name(&self) -> &'static str {
        NAME
    }
}

/// The `mcap` crate's streaming reader with `options`, able to read zstd chunks.
pub fn linear_reader(options: LinearReaderOptions) -> LinearReader {
    let mut reader = LinearReader::new_with_options(options);
    // Registration fails only for an empty name; were it to fail, every zstd chunk would be
    // reported as of an unknown compression, never read wrongly.
    let registered = reader.add_decompressor(ZstdChunks::default());
    debug_assert!(registered.is_ok(), "{registered:?}");
    reader
}
