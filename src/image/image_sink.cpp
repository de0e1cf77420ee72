#include "src/image/image_sink.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <algorithm>
#include <filesystem>
#include <mutex>
#include <system_error>
#include <thread>

#include <Imath/half.h>
#include <OpenImageIO/imageio.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "src/image/png_writer.h"

namespace ell {
namespace {

std::string Extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  if (!ext.empty()) ext.erase(0, 1);
  for (char& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return ext;
}

OIIO::TypeDesc TypeOf(PixelType t) {
  return t == PixelType::kF32 ? OIIO::TypeDesc::FLOAT : OIIO::TypeDesc::UINT8;
}

// TIFF's compression when none is asked for: zip (deflate, OpenImageIO's default for tif)
// at zlib level 5, whose files of rendered frames are near level 6's, in less time.
// PERF: tools/output_bench.py, tif rows
constexpr const char* kTiffDefaultCompression = "zip:5";

OIIO::ImageSpec MakeSpec(const OutputSpec& s, const std::string& ext,
                         const std::string& compression) {
  OIIO::ImageSpec spec(s.width, s.height, s.channels, TypeOf(s.type));
  if (!compression.empty())
    spec.attribute("compression", compression);
  else if (ext == "tif" || ext == "tiff")
    spec.attribute("compression", kTiffDefaultCompression);
  if (s.file_half) spec.set_format(OIIO::TypeDesc::HALF);  // converted from float on write
  if (s.channels == 4) spec.alpha_channel = 3;
  // Linear values (contract: no gamma); 8-bit files still carry them as they are.
  spec.attribute("oiio:ColorSpace", "Linear");
  // Coverage alpha is straight (docs/contract.md): colour is not premultiplied, so OIIO must not
  // un-premultiply it on the way out.
  spec.attribute("oiio:UnassociatedAlpha", 1);
  return spec;
}

// OpenImageIO compresses a band's TIFF strips in its thread pool only when the pool has
// two threads or more, and it sizes the pool one less than its "threads" setting, which is
// the core count by default: on a 2-core machine, never. Raised once to two more than the
// cores (unless the process chose a count of its own).
void LetOiioCompressInParallel() {
  static std::once_flag once;
  std::call_once(once, [] {
    const int cores = int(std::max(1u, std::thread::hardware_concurrency()));
    const int threads = OIIO::get_int_attribute("threads");
    if (threads == 0 || threads == cores) OIIO::attribute("threads", cores + 2);
  });
}

// Creates a new, empty file beside `path`, named `path` + ".XXXXXX.tmp" with a random part
// no other render shares (mkstemps creates it exclusively), with the permissions an
// ordinary new file gets (0666 less the umask: mkstemps makes it 0600). Returns its name.
std::string CreateTemporary(const std::string& path) {
  std::string name = path + ".XXXXXX.tmp";
  const int fd = mkstemps(name.data(), 4);
  if (fd < 0) throw ImageError("cannot write '" + path + "': " + std::strerror(errno));
  const mode_t mask = umask(0);
  umask(mask);
  fchmod(fd, 0666 & ~mask);
  close(fd);
  return name;
}

}  // namespace

OutputSpec ChooseOutputSpec(const std::string& path, int width, int height, bool alpha,
                            bool want_float, bool half) {
  const std::string ext = Extension(path);
  auto probe = OIIO::ImageOutput::create(path);
  if (!probe) {
    OIIO::geterror();  // clear OIIO's pending message; ours names the problem
    throw ImageError("cannot write '" + path + "': unknown image format '" +
                     (ext.empty() ? std::string("(no extension)") : "." + ext) +
                     "' (use png, jpg, tif, exr, ppm, ...)");
  }
  OutputSpec spec{width, height, alpha ? 4 : 3, PixelType::kU8};
  const bool float_native = ext == "exr" || ext == "hdr";
  const bool float_ok = float_native || ext == "tif" || ext == "tiff";
  if (want_float && !float_ok)
    throw ImageError("cannot write '" + path + "': ." + ext +
                     " holds 8-bit pixels only; --float needs tif or exr");
  if (float_native || want_float) spec.type = PixelType::kF32;
  if (half && ext != "exr")
    throw ImageError("cannot write '" + path + "': --half is for exr files (16-bit float "
                     "channels), not ." + ext);
  spec.file_half = half;
  if (alpha && !probe->supports("alpha"))
    throw ImageError("cannot write '" + path + "': ." + ext +
                     " cannot store an alpha channel (--alpha); use png, tif or exr");
  if (ext == "hdr" && alpha)
    throw ImageError("cannot write '" + path + "': .hdr cannot store an alpha channel");
  return spec;
}

std::uint64_t FrameBytes(const OutputSpec& s) {
  const std::uint64_t per_channel = s.type == PixelType::kF32 ? 4 : 1;
  return std::uint64_t(s.width) * std::uint64_t(s.height) * std::uint64_t(s.channels) *
         per_channel;
}

void CheckMemoryFits(std::uint64_t bytes, const std::string& what) {
  const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGE_SIZE);
  const std::uint64_t physical = pages > 0 && page > 0 ? std::uint64_t(pages) * page : 0;
  // Leave a quarter of memory for everything else; a render that would swap or be
  // OOM-killed halfway is refused before any work.
  if (physical && bytes > physical / 4 * 3) {
    char msg[512];
    std::snprintf(msg, sizeof msg,
                  "%s need %.1f GiB, more than this machine can hold (%.1f GiB of memory)",
                  what.c_str(), bytes / 1073741824.0, physical / 1073741824.0);
    throw ImageError(msg);
  }
}

Framebuffer::Framebuffer(const OutputSpec& spec)
    : spec_(spec),
      bytes_(FrameBytes(spec)),
      data_(static_cast<std::byte*>(AllocateBytes(bytes_, 64)), Free{bytes_}) {}

PixelBuffer Framebuffer::View() {
  PixelBuffer b;
  b.data = data_.get();
  b.type = spec_.type;
  b.channels = spec_.channels;
  b.row_stride = std::ptrdiff_t(spec_.width) * spec_.channels;
  b.y_origin = 0;
  b.non_temporal = bytes_ >= kNonTemporalBytes;
  return b;
}

ImageSink::ImageSink(const std::string& path, const OutputSpec& spec,
                     const std::string& compression)
    : path_(path), spec_(spec) {
  const std::string ext = Extension(path);
  int png_level = 0;
  const bool own_png = ext == "png";
  if (own_png && !PngWriterLevel(compression, png_level))
    Fail("png's compression is zip:0 to zip:9 (or zip, the default level), got '" +
         compression + "'");
  if (!own_png) {
    out_ = OIIO::ImageOutput::create(path);
    if (!out_) Fail("unknown image format");
  }
  std::error_code ec;
  const auto parent = std::filesystem::path(path).parent_path();
  if (!parent.empty() && !std::filesystem::is_directory(parent, ec))
    Fail("directory '" + parent.string() + "' does not exist");
  temp_path_ = CreateTemporary(path);
  if (own_png) {
    try {
      png_ = std::make_unique<PngWriter>(temp_path_, spec, png_level);
    } catch (const ImageError&) {
      Discard();
      throw;
    }
    return;
  }
  LetOiioCompressInParallel();
  if (!out_->open(temp_path_, MakeSpec(spec, ext, compression))) Fail(out_->geterror());
}

ImageSink::~ImageSink() {
  if (!committed_) Discard();
}

void ImageSink::Discard() noexcept {
  png_.reset();
  if (out_) {
    out_->close();
    out_.reset();
  }
  std::error_code ec;
  if (!temp_path_.empty()) std::filesystem::remove(temp_path_, ec);
}

void ImageSink::Fail(const std::string& what) {
  Discard();
  throw ImageError("cannot write '" + path_ + "': " + (what.empty() ? "unknown error" : what));
}

void ImageSink::Write(const Framebuffer& frame) {
  if (png_ || spec_.file_half) {
    WriteRows(0, spec_.height, frame.data());
  } else if (!out_->write_image(TypeOf(spec_.type), frame.data())) {
    Fail(out_->geterror());
  }
  Commit();
}

void ImageSink::WriteRows(int y0, int y1, const void* rows) {
  if (png_) {
    try {
      png_->WriteRows(y0, y1, rows);
    } catch (const ImageError&) {
      Discard();
      throw;
    }
    return;
  }
  if (spec_.file_half) {
    // To 16-bit floats here, on every core: OpenImageIO would convert the band on the one
    // writing thread before OpenEXR's threads compress it. Imath rounds to nearest, ties to
    // even, as OpenImageIO's own conversion does.
    const std::size_t row = std::size_t(spec_.width) * std::size_t(spec_.channels);
    half_rows_.resize(row * std::size_t(y1 - y0));
    const float* in = static_cast<const float*>(rows);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, half_rows_.size(), row),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                        for (std::size_t i = r.begin(); i != r.end(); ++i)
                          half_rows_[i] = imath_float_to_half(in[i]);
                      });
    if (!out_->write_scanlines(y0, y1, 0, OIIO::TypeDesc::HALF, half_rows_.data()))
      Fail(out_->geterror());
    return;
  }
  if (!out_->write_scanlines(y0, y1, 0, TypeOf(spec_.type), rows)) Fail(out_->geterror());
}

void ImageSink::Commit() {
  if (png_) {
    try {
      png_->Close();
    } catch (const ImageError&) {
      Discard();
      throw;
    }
    png_.reset();
  } else {
    if (!out_->close()) Fail(out_->geterror());
    out_.reset();
  }
  std::error_code ec;
  std::filesystem::rename(temp_path_, path_, ec);
  if (ec) Fail(ec.message());
  committed_ = true;
}

}  // namespace ell
