// Image output through OpenImageIO: the format follows the file's
// extension; pixels go to a temporary of the render's own beside the target (OUT.XXXXXX.tmp,
// created exclusively), renamed onto OUT only when everything was written, so a failure never
// leaves a partial or half-written file, and renders writing one target at once each leave a
// whole image (the last rename wins).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "src/base/big_vector.h"
#include "src/base/pixel_buffer.h"

#include <OpenImageIO/oiioversion.h>

namespace OIIO_NAMESPACE { class ImageOutput; }

namespace ell {

class PngWriter;

class ImageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct OutputSpec {
  int width = 0, height = 0;
  int channels = 3;  // 3 = RGB, 4 = RGB + coverage alpha
  PixelType type = PixelType::kU8;
  // Float pixels stored as 16-bit floats in the file (exr --half): the render's pixels
  // stay float, OpenImageIO converts them as it writes.
  bool file_half = false;
};

// Pixel type for `path`: float for formats that hold linear float pixels by nature (exr,
// hdr), or when `want_float` asks for it and the format takes float (tif); 8-bit otherwise.
// `half`: exr's channels 16-bit floats. Throws ImageError for an unknown extension or a
// combination the format cannot store.
OutputSpec ChooseOutputSpec(const std::string& path, int width, int height, bool alpha,
                            bool want_float, bool half = false);

// A frame's pixels in memory, interleaved, rows top to bottom. Not zero-filled: the
// renderer writes every pixel.
class Framebuffer {
 public:
  explicit Framebuffer(const OutputSpec& spec);
  const OutputSpec& spec() const { return spec_; }
  PixelBuffer View();
  const void* data() const { return data_.get(); }
  std::size_t bytes() const { return bytes_; }

 private:
  OutputSpec spec_;
  std::size_t bytes_;
  struct Free {
    std::size_t bytes;
    void operator()(std::byte* p) const noexcept { FreeBytes(p, bytes, 64); }
  };
  std::unique_ptr<std::byte[], Free> data_;
};

// Bytes a whole frame takes in memory.
std::uint64_t FrameBytes(const OutputSpec& spec);

// Refuses `bytes` of buffers that this machine cannot hold (more than three quarters of its
// physical memory), before any work: throws ImageError naming `what`.
void CheckMemoryFits(std::uint64_t bytes, const std::string& what);

// Writes one image file. The constructor opens the temporary (so a bad path fails before any
// rendering); WriteRows() streams rows in order, Commit() closes and renames onto the
// target; Write() does both for a whole frame. Destroying a sink that was not committed
// removes the temporary.
class ImageSink {
 public:
  // `compression`: png zip:0 .. zip:9 (PngWriter's zlib level; empty or zip: its default);
  // else OpenImageIO's "compression" (tif: none, lzw, zip, packbits; exr: none, zip, zips,
  // piz, rle, pxr24, b44, dwaa, dwab), empty: the format's default. PNG files are the
  // project's own PngWriter's (every core compresses); every other format is OpenImageIO's.
  ImageSink(const std::string& path, const OutputSpec& spec,
            const std::string& compression = "");
  ~ImageSink();
  ImageSink(const ImageSink&) = delete;
  ImageSink& operator=(const ImageSink&) = delete;

  void Write(const Framebuffer& frame);
  // Rows [y0, y1), contiguous, in order from the top. Throws ImageError.
  void WriteRows(int y0, int y1, const void* rows);
  void Commit();
  const std::string& temp_path() const { return temp_path_; }

 private:
  [[noreturn]] void Fail(const std::string& what);
  void Discard() noexcept;  // closes the writer and removes the temporary

  std::string path_, temp_path_;
  OutputSpec spec_;
  std::unique_ptr<OIIO::ImageOutput> out_;  // or
  std::unique_ptr<PngWriter> png_;
  std::vector<std::uint16_t> half_rows_;  // file_half: a band as 16-bit floats
  bool committed_ = false;
};

}  // namespace ell
