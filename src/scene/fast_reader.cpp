#include "src/scene/fast_reader.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <thread>
#include <vector>

namespace ell {
namespace {

bool IsSpace(char c) { return c == ' ' || c == '\n' || c == '\r' || c == '\t'; }

class Cursor {
 public:
  Cursor(const char* p, const char* end) : p_(p), end_(end) {}
  const char* pos() const { return p_; }
  bool AtEnd() { return Skip(), p_ == end_; }
  void Skip() {
    while (p_ != end_ && IsSpace(*p_)) ++p_;
  }
  bool Eat(char c) {
    Skip();
    if (p_ == end_ || *p_ != c) return false;
    ++p_;
    return true;
  }
  bool Peek(char c) { return Skip(), p_ != end_ && *p_ == c; }

  // A key: plain ASCII without escapes.
  bool Key(std::string_view& key) {
    if (!Eat('"')) return false;
    const char* start = p_;
    while (p_ != end_ && *p_ != '"') {
      if (*p_ == '\\' || static_cast<unsigned char>(*p_) < 0x20 ||
          static_cast<unsigned char>(*p_) >= 0x80)
        return false;
      ++p_;
    }
    if (p_ == end_) return false;
    key = std::string_view(start, std::size_t(p_ - start));
    ++p_;
    return Eat(':');
  }

  // A JSON number, converted as nlohmann does: integer tokens through int64 / uint64 (so
  // "-0" is +0), others correctly rounded. Must be finite.
  bool Number(double& out) {
    Skip();
    const char* start = p_;
    if (p_ != end_ && *p_ == '-') ++p_;
    if (p_ == end_ || !(*p_ >= '0' && *p_ <= '9')) return false;
    if (*p_ == '0' && p_ + 1 != end_ && p_[1] >= '0' && p_[1] <= '9') return false;  // 01
    while (p_ != end_ && *p_ >= '0' && *p_ <= '9') ++p_;
    bool integer = true;
    if (p_ != end_ && *p_ == '.') {
      integer = false, ++p_;
      if (p_ == end_ || !(*p_ >= '0' && *p_ <= '9')) return false;
      while (p_ != end_ && *p_ >= '0' && *p_ <= '9') ++p_;
    }
    if (p_ != end_ && (*p_ == 'e' || *p_ == 'E')) {
      integer = false, ++p_;
      if (p_ != end_ && (*p_ == '+' || *p_ == '-')) ++p_;
      if (p_ == end_ || !(*p_ >= '0' && *p_ <= '9')) return false;
      while (p_ != end_ && *p_ >= '0' && *p_ <= '9') ++p_;
    }
    if (integer) {
      if (*start == '-') {
        std::int64_t i;
        if (std::from_chars(start, p_, i).ec == std::errc{}) return out = double(i), true;
      } else {
        std::uint64_t u;
        if (std::from_chars(start, p_, u).ec == std::errc{}) return out = double(u), true;
      }
      // Out of 64-bit range: nlohmann reads it as a double, as below.
    }
    const auto r = std::from_chars(start, p_, out);
    return r.ec == std::errc{} && r.ptr == p_ && std::isfinite(out);
  }

  bool Colour(glm::dvec3& c) {
    if (!Eat('[')) return false;
    for (int k = 0; k < 3; ++k) {
      if (k && !Eat(',')) return false;
      if (!Number(c[k]) || !(c[k] >= 0.0 && c[k] <= 1.0)) return false;
    }
    return Eat(']');
  }

  // One ellipsoid object with exactly the ten keys, every value valid.
  bool Element(Ellipsoids& out) {
    if (!Eat('{')) return false;
    double v[7];  // x y z a b c n
    Material m;
    unsigned seen = 0;
    for (bool first = true; !Peek('}'); first = false) {
      if (!first && !Eat(',')) return false;
      std::string_view key;
      if (!Key(key)) return false;
      int slot = -1;
      glm::dvec3* colour = nullptr;
      if (key.size() == 1) {
        static constexpr char kKeys[] = "xyzabcn";
        const char* at = std::strchr(kKeys, key[0]);
        if (at && *at) slot = int(at - kKeys);
      } else if (key == "ambient") {
        colour = &m.ambient, slot = 7;
      } else if (key == "diffuse") {
        colour = &m.diffuse, slot = 8;
      } else if (key == "specular") {
        colour = &m.specular, slot = 9;
      }
      if (slot < 0 || (seen & (1u << slot))) return false;  // unknown or repeated key
      seen |= 1u << slot;
      if (colour ? !Colour(*colour) : !Number(v[slot])) return false;
    }
    ++p_;  // '}'
    if (seen != (1u << 10) - 1) return false;
    // The loader's ranges (src/scene/scene.h); anything outside gets the DOM reader's message.
    for (int k = 0; k < 3; ++k)
      if (!(std::abs(v[k]) <= kMaxCoordinate && v[3 + k] >= kMinLength && v[3 + k] <= kMaxLength))
        return false;
    if (!(v[6] >= 0)) return false;
    m.n = v[6];
    out.Add({v[0], v[1], v[2]}, {v[3], v[4], v[5]}, m);
    return true;
  }

 private:
  const char* p_;
  const char* end_;
};

// Elements from `p` (just after '[' or a ',') up to `stop`: true when the last element
// ended exactly at `stop` (followed by ',' there) or the array closed before `end`.
bool ReadRange(const char* p, const char* stop, const char* end, Ellipsoids& out,
               const char** resume) {
  Cursor c(p, end);
  if (c.Peek(']')) return *resume = c.pos(), true;  // empty array
  for (;;) {
    if (!c.Element(out)) return false;
    if (c.Peek(']')) return *resume = c.pos(), true;
    if (!c.Eat(',')) return false;
    c.Skip();
    if (c.pos() >= stop) return *resume = c.pos(), true;
  }
}

void Append(Ellipsoids& to, const Ellipsoids& from) {
  auto cat = [](auto& a, const auto& b) { a.insert(a.end(), b.begin(), b.end()); };
  cat(to.geometry, from.geometry);
  cat(to.material, from.material);
}

}  // namespace

bool ReadClassFormatFast(const char* begin, const char* end, Ellipsoids& out, int threads) {
  Cursor head(begin, end);
  if (!head.Eat('[')) return false;
  const char* first = head.pos();
  // Split points: the first '{' after each k/threads of the text. A split is only used if
  // the part before it, parsed as elements, ends exactly there: that proves the '{' starts
  // an element (it was not inside a key), so the parts join into the one sequential parse.
  threads = std::max(1, threads);
  std::vector<const char*> starts{first};
  for (int k = 1; k < threads; ++k) {
    const char* s = first + (end - first) * k / threads;
    while (s < end && *s != '{') ++s;
    if (s >= end || s <= starts.back()) break;
    starts.push_back(s);
  }
  const std::size_t parts = starts.size();
  std::vector<Ellipsoids> local(parts);
  std::vector<const char*> resume(parts, nullptr);
  std::vector<char> ok(parts, 0);
  const std::size_t estimate = std::size_t(end - begin) / 150 / parts + 1;
  auto run = [&](std::size_t k) {
    Ellipsoids& e = local[k];
    // Ellipsoids' arrays are BigVectors (src/base/big_vector.h): reserving huge-page backed.
    e.geometry.reserve(estimate);
    e.material.reserve(estimate);
    const char* stop = k + 1 < parts ? starts[k + 1] : end;
    ok[k] = ReadRange(starts[k], stop, end, e, &resume[k]);
  };
  std::vector<std::thread> workers;
  for (std::size_t k = 1; k < parts; ++k) workers.emplace_back(run, k);
  run(0);
  for (std::thread& t : workers) t.join();
  for (std::size_t k = 0; k < parts; ++k) {
    if (!ok[k]) return false;
    if (k + 1 < parts) {
      // Part k must end with ',' just before the next part's '{' (only whitespace between).
      if (resume[k] > starts[k + 1]) return false;
      Cursor gap(resume[k], starts[k + 1]);
      if (!gap.AtEnd()) return false;
    }
  }
  // The last part ended at ']': only whitespace may follow.
  Cursor tail(resume[parts - 1], end);
  if (!tail.Eat(']') || !tail.AtEnd()) return false;
  out = std::move(local[0]);
  for (std::size_t k = 1; k < parts; ++k) Append(out, local[k]);
  return true;
}

}  // namespace ell
