// Per-target helper: one quantity of K packets shaded in step, held as lanes. Highway's
// vectors are never elements of arrays or members of structs (on SVE and RVV they are
// sizeless types, which neither may hold), so the kernels keep such values here and load
// and store them a packet at a time. Every loop over the packets is unrolled whole
// (HWY_UNROLL), so each packet's slice sits at a constant offset and, on the fixed-width
// targets, the compiler keeps it in a register (what it does not spill) as it would a
// local vector. Included after hwy/highway.h, once per target; the include guard flips
// with HWY_TARGET_TOGGLE.
#if defined(ELL_KERNELS_PACKETS_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef ELL_KERNELS_PACKETS_INL_H_
#undef ELL_KERNELS_PACKETS_INL_H_
#else
#define ELL_KERNELS_PACKETS_INL_H_
#endif

#include <cstddef>

#include "hwy/highway.h"

HWY_BEFORE_NAMESPACE();
namespace ell::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// K vectors of tag D: packet p's is Get(p), replaced by Set(p, v). Masks are kept as
// vectors (hn::VecFromMask) in an array of the matching integer tag.
template <class D, std::size_t K>
class PacketArray {
 public:
  using V = hn::Vec<D>;
  HWY_INLINE V Get(std::size_t p) const {
    const D d;
    return hn::Load(d, lanes_ + p * hn::Lanes(d));
  }
  HWY_INLINE void Set(std::size_t p, V v) {
    const D d;
    hn::Store(v, d, lanes_ + p * hn::Lanes(d));
  }

 private:
  HWY_ALIGN hn::TFromD<D> lanes_[K * hn::MaxLanes(D())];
};

}  // namespace ell::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#endif  // ELL_KERNELS_PACKETS_INL_H_
