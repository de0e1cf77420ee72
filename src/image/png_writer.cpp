#include "src/image/png_writer.h"

#include <zlib.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

namespace ell {
namespace {

// Filtered bytes a piece holds, about: big enough that a piece's flush and fresh window cost
// nothing measurable in size, small enough that a band has pieces for every core.
constexpr std::size_t kPieceBytes = std::size_t(1) << 20;

void PutBig32(std::uint8_t* p, std::uint32_t v) {
  p[0] = std::uint8_t(v >> 24), p[1] = std::uint8_t(v >> 16), p[2] = std::uint8_t(v >> 8);
  p[3] = std::uint8_t(v);
}

// One thread's compressor, reset for each piece (deflateInit's allocation made once).
struct Deflater {
  explicit Deflater(int level) {
    if (deflateInit2(&z, level, Z_DEFLATED, -15, 8, Z_DEFAULT_STRATEGY) != Z_OK) ok = false;
  }
  ~Deflater() {
    if (ok) deflateEnd(&z);
  }
  Deflater(const Deflater&) = delete;
  Deflater& operator=(const Deflater&) = delete;
  z_stream z{};
  bool ok = true;
  PngWriter::Bytes filtered;  // the piece's rows, filtered
};

}  // namespace

// Each thread's compressor, kept across the frame's bands.
struct PngWriter::Compressors {
  tbb::enumerable_thread_specific<std::unique_ptr<Deflater>> per_thread;
};

bool PngWriterLevel(const std::string& compression, int& level) {
  if (compression.empty() || compression == "zip") {
    level = kPngDefaultLevel;
    return true;
  }
  if (compression.size() == 5 && compression.compare(0, 4, "zip:") == 0 &&
      compression[4] >= '0' && compression[4] <= '9') {
    level = compression[4] - '0';
    return true;
  }
  return false;
}

PngWriter::PngWriter(const std::string& path, const OutputSpec& spec, int level)
    : path_(path), spec_(spec), level_(level), compressors_(std::make_unique<Compressors>()) {
  if (spec.type != PixelType::kU8 || (spec.channels != 3 && spec.channels != 4))
    throw ImageError("cannot write '" + path + "': png holds 8-bit RGB or RGBA here");
  file_ = std::fopen(path.c_str(), "wb");
  if (!file_) throw ImageError("cannot write '" + path + "': " + std::strerror(errno));
  static const std::uint8_t kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (std::fwrite(kSignature, 1, 8, file_) != 8) Fail(std::strerror(errno));
  std::uint8_t ihdr[13];
  PutBig32(ihdr, std::uint32_t(spec.width));
  PutBig32(ihdr + 4, std::uint32_t(spec.height));
  ihdr[8] = 8;                               // bits per channel
  ihdr[9] = spec.channels == 4 ? 6 : 2;      // RGBA or RGB
  ihdr[10] = ihdr[11] = ihdr[12] = 0;        // deflate, adaptive filtering, no interlace
  Chunk("IHDR", ihdr, sizeof ihdr);
  // Linear values (the contract: no gamma), as OpenImageIO marks them.
  std::uint8_t gama[4];
  PutBig32(gama, 100000);
  Chunk("gAMA", gama, sizeof gama);
  static const char kColorSpace[] = "oiio:ColorSpace\0Linear";
  Chunk("tEXt", kColorSpace, sizeof kColorSpace - 1);
  // The zlib stream's header: deflate, 32 KiB window, the level's class, no dictionary.
  const std::uint8_t flevel = level_ <= 1 ? 0 : level_ <= 5 ? 1 : level_ == 6 ? 2 : 3;
  std::uint8_t header[2] = {0x78, std::uint8_t(flevel << 6)};
  header[1] = std::uint8_t(header[1] + (31 - (header[0] * 256 + header[1]) % 31) % 31);
  Chunk("IDAT", header, sizeof header);
}

PngWriter::~PngWriter() {
  if (file_) std::fclose(file_);
}

void PngWriter::Fail(const std::string& what) {
  if (file_) std::fclose(file_), file_ = nullptr;
  throw ImageError("cannot write '" + path_ + "': " + what);
}

void PngWriter::Chunk(const char type[4], const void* data, std::size_t bytes) {
  std::uint8_t head[8];
  PutBig32(head, std::uint32_t(bytes));
  std::memcpy(head + 4, type, 4);
  std::uint32_t crc = std::uint32_t(crc32(0, head + 4, 4));
  // (zlib's crc32 of a null buffer is its initial value, not a continuation.)
  if (bytes > 0) crc = std::uint32_t(crc32_z(crc, static_cast<const Bytef*>(data), bytes));
  std::uint8_t tail[4];
  PutBig32(tail, crc);
  if (std::fwrite(head, 1, 8, file_) != 8 ||
      (bytes > 0 && std::fwrite(data, 1, bytes, file_) != bytes) ||
      std::fwrite(tail, 1, 4, file_) != 4)
    Fail(std::strerror(errno));
}

void PngWriter::WriteRows(int y0, int y1, const void* rows) {
  if (y0 != next_row_ || y1 < y0 || y1 > spec_.height) Fail("rows out of order");
  next_row_ = y1;
  const std::size_t row_bytes = std::size_t(spec_.width) * std::size_t(spec_.channels);
  const int piece_rows = int(std::max<std::size_t>(1, kPieceBytes / (row_bytes + 1)));
  const int count = (y1 - y0 + piece_rows - 1) / piece_rows;
  if (pieces_.size() < std::size_t(count)) pieces_.resize(std::size_t(count));
  // Per piece: the Adler-32 and length of its filtered rows, the length compressed.
  std::vector<std::uint32_t> adlers(std::size_t(count), 0);
  std::vector<std::size_t> inputs(std::size_t(count), 0), lengths(std::size_t(count), 0);
  auto& deflaters = compressors_->per_thread;
  std::atomic<bool> failed{false};  // set by any piece
  auto compress = [&](int i) {
    std::unique_ptr<Deflater>& d = deflaters.local();
    if (!d) d = std::make_unique<Deflater>(level_);
    const int r0 = y0 + i * piece_rows, r1 = std::min(y1, r0 + piece_rows);
    // "up": each byte less the one above it (the row above the image is zeros).
    const std::size_t filtered_bytes = std::size_t(r1 - r0) * (row_bytes + 1);
    d->filtered.Reserve(filtered_bytes);
    for (int y = r0; y < r1; ++y) {
      const std::uint8_t* src = static_cast<const std::uint8_t*>(rows) + std::size_t(y - y0) * row_bytes;
      const std::uint8_t* above = y > y0 ? src - row_bytes : y > 0 ? last_row_.data() : nullptr;
      std::uint8_t* dst = d->filtered.data.get() + std::size_t(y - r0) * (row_bytes + 1);
      dst[0] = 2;
      if (above) {
        for (std::size_t k = 0; k < row_bytes; ++k) dst[1 + k] = std::uint8_t(src[k] - above[k]);
      } else {
        std::memcpy(dst + 1, src, row_bytes);
      }
    }
    Bytes& out = pieces_[std::size_t(i)];
    z_stream& z = d->z;
    if (!d->ok || deflateReset(&z) != Z_OK) {
      failed = true;
      return;
    }
    out.Reserve(deflateBound(&z, uLong(filtered_bytes)) + 16);
    z.next_in = d->filtered.data.get();
    z.avail_in = uInt(filtered_bytes);
    z.next_out = out.data.get();
    z.avail_out = uInt(out.size);
    // A sync flush: the piece ends on a byte boundary, with no final block.
    if (deflate(&z, Z_SYNC_FLUSH) != Z_OK || z.avail_in != 0) failed = true;
    inputs[std::size_t(i)] = filtered_bytes;
    lengths[std::size_t(i)] = out.size - z.avail_out;
    adlers[std::size_t(i)] = std::uint32_t(adler32_z(1, d->filtered.data.get(), filtered_bytes));
  };
  // One piece (a small frame's band) on this thread: no oneTBB work to set up for it.
  if (count == 1)
    compress(0);
  else
    tbb::parallel_for(0, count, compress);
  if (failed) Fail("zlib could not compress the rows");
  // The band's last row, above the next band's first.
  if (y1 > y0) {
    const auto* last = static_cast<const std::uint8_t*>(rows) + std::size_t(y1 - y0 - 1) * row_bytes;
    last_row_.assign(last, last + row_bytes);
  }
  for (int i = 0; i < count; ++i) {
    adler_ = std::uint32_t(
        adler32_combine(adler_, adlers[std::size_t(i)], z_off_t(inputs[std::size_t(i)])));
    Chunk("IDAT", pieces_[std::size_t(i)].data.get(), lengths[std::size_t(i)]);
  }
}

void PngWriter::Close() {
  if (next_row_ != spec_.height) Fail("the image is incomplete");
  // A final block holding nothing (fixed Huffman codes, the end-of-block code), then the
  // Adler-32 of every filtered byte.
  std::uint8_t end[6] = {0x03, 0x00};
  PutBig32(end + 2, adler_);
  Chunk("IDAT", end, sizeof end);
  Chunk("IEND", nullptr, 0);
  const bool ok = std::fflush(file_) == 0 && !std::ferror(file_);
  const int err = errno;
  std::fclose(file_);
  file_ = nullptr;
  if (!ok) throw ImageError("cannot write '" + path_ + "': " + std::strerror(err));
}

}  // namespace ell
