#include "core/lc_harris.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <functional>
#include <type_traits>
#include <utility>

#include "core/check.hpp"
#include "core/timing.hpp"

// How LC-Harris finds the `recent` newest pixels of a window fast.
//
// The surface stores an int32 arrival index per pixel and polarity (0 = never fired). Arrival
// indices are distinct, so for each event there is a threshold T at which exactly `recent` cells
// of its window are >= T, and the patch is the set of those cells. The window is loaded into
// vector registers (each vector blended from at most two unaligned row loads), and T is found by
// a search on the count of cells >= t, each count one vector compare per eight cells packed to a
// bit mask (whose popcount is the count and which, at T, is the patch):
//   - a first bracket from the threshold last found in the same 4x4 block of pixels (a good guess:
//     neighbouring events see nearly the same recent history) and two probes around it;
//   - interpolation on the count within the bracket (bisection when a step does not halve it);
//   - near the target, exact single-cell steps: the smallest index above the bracket's low end,
//     or the largest below its high end (vector min / max reductions).
// On the real recordings about 1.5 dependent steps follow the first bracket on average. The
// window is loaded before the event's own stamp is stored (a vector load over a just-stored cell
// would wait for the store to retire) and the centre set in the registers.
//
// The kernel is one template compiled twice: with portable vector operations (four lanes) for
// the baseline ISA and, on x86-64 with GCC or Clang, with AVX2 + POPCNT (eight lanes, and the
// cells' ages saturated to 16 bits so that one compare covers sixteen cells), chosen once, at
// construction, from what the CPU reports. Both give identical results: the selection and the
// scores are integer; the final score arithmetic is the same double code.
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define NOCTUA_LC_AVX2 1
#include <immintrin.h>
#define NOCTUA_LC_TARGET_AVX2 __attribute__((target("avx2,popcnt"), flatten))
#else
#define NOCTUA_LC_AVX2 0
#endif

#if defined(__GNUC__) || defined(__clang__)
#define NOCTUA_LC_INLINE inline __attribute__((always_inline))
#else
#define NOCTUA_LC_INLINE inline
#endif

// The eight-lane vector helpers below take and return 32-byte vectors; they are always inlined,
// so the calling convention that -Wpsabi warns about for non-AVX builds never applies.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wpsabi"
#endif

namespace noctua {

int BinaryPatch::count() const {
  int n = 0;
  for (uint16_t r : rows) n += std::popcount(r);
  return n;
}

namespace {

/// A patch as a 128-bit set: bit r * side + c is column c of row r.
struct Bits128 {
  uint64_t lo = 0;
  uint64_t hi = 0;
};

constexpr Bits128 operator&(Bits128 a, Bits128 b) { return {a.lo & b.lo, a.hi & b.hi}; }
constexpr Bits128 operator^(Bits128 a, Bits128 b) { return {a.lo ^ b.lo, a.hi ^ b.hi}; }
constexpr Bits128 operator~(Bits128 a) { return {~a.lo, ~a.hi}; }
constexpr Bits128 operator|(Bits128 a, Bits128 b) { return {a.lo | b.lo, a.hi | b.hi}; }
/// a >> n for 0 < n < 64.
constexpr Bits128 Shr(Bits128 a, int n) { return {(a.lo >> n) | (a.hi << (64 - n)), a.hi >> n}; }

/// Bit count by the SWAR sum, which compilers turn into one POPCNT where the target has it (the
/// AVX2 build) and which stays inline on the baseline ISA (std::popcount calls libgcc there).
NOCTUA_LC_INLINE int Popcount64(uint64_t x) {
  x = x - ((x >> 1) & 0x5555555555555555ull);
  x = (x & 0x3333333333333333ull) + ((x >> 2) & 0x3333333333333333ull);
  x = (x + (x >> 4)) & 0x0F0F0F0F0F0F0F0Full;
  return static_cast<int>((x * 0x0101010101010101ull) >> 56);
}
NOCTUA_LC_INLINE int Popcount(Bits128 a) { return Popcount64(a.lo) + Popcount64(a.hi); }

/// Bits (c, r) of a side x side patch with c < cols and r < rows.
constexpr Bits128 RectMask(int side, int cols, int rows) {
  Bits128 m;
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const int bit = r * side + c;
      if (bit < 64) {
        m.lo |= uint64_t{1} << bit;
      } else {
        m.hi |= uint64_t{1} << (bit - 64);
      }
    }
  }
  return m;
}

/// Four and eight int32 lanes (GCC/Clang vector extensions): the portable build works on four
/// (one SSE2 register on x86-64), the AVX2 build on eight (one AVX2 register).
using V4 = int32_t __attribute__((vector_size(16)));
using V8 = int32_t __attribute__((vector_size(32)));

template <int kN>
using Vec = std::conditional_t<kN == 4, V4, V8>;

template <int kN>
NOCTUA_LC_INLINE Vec<kN> LoadVec(const int32_t* p) {
  Vec<kN> v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
template <int kN>
NOCTUA_LC_INLINE Vec<kN> Splat(int32_t t) {
  return Vec<kN>{} + t;
}
/// Lane l holds first + l (bits = false) or first << l (bits = true).
template <int kN, std::size_t... kI>
constexpr Vec<kN> LaneValues(uint32_t first, bool bits, std::index_sequence<kI...>) {
  return Vec<kN>{static_cast<int32_t>(bits ? first << kI : first + kI)...};
}
/// Lane indices 0, 1, ...
template <int kN>
constexpr Vec<kN> kLanes = LaneValues<kN>(0, false,
                                          std::make_index_sequence<static_cast<std::size_t>(kN)>{});
template <class V>
NOCTUA_LC_INLINE V Min(const V& a, const V& b) {
  return a < b ? a : b;
}
template <class V>
NOCTUA_LC_INLINE V Max(const V& a, const V& b) {
  return a > b ? a : b;
}
/// The four lanes of v folded into its first one by op (pairs two apart, then neighbours).
template <class Op>
NOCTUA_LC_INLINE int32_t Fold4(V4 m, Op op) {
  m = op(m, __builtin_shufflevector(m, m, 2, 3, 0, 1));
  m = op(m, __builtin_shufflevector(m, m, 1, 0, 3, 2));
  return m[0];
}
template <class Op>
NOCTUA_LC_INLINE int32_t Fold(const V4& v, Op op) {
  return Fold4(v, op);
}
template <class Op>
NOCTUA_LC_INLINE int32_t Fold(const V8& v, Op op) {
  return Fold4(
      op(__builtin_shufflevector(v, v, 0, 1, 2, 3), __builtin_shufflevector(v, v, 4, 5, 6, 7)), op);
}
struct MinOp {
  NOCTUA_LC_INLINE V4 operator()(const V4& a, const V4& b) const { return Min(a, b); }
};
struct MaxOp {
  NOCTUA_LC_INLINE V4 operator()(const V4& a, const V4& b) const { return Max(a, b); }
};
struct OrOp {
  NOCTUA_LC_INLINE V4 operator()(const V4& a, const V4& b) const { return a | b; }
};

/// Bit weights of the vectors of a 32-cell mask word: lane l of vector q is 1 << (kN q + l).
template <int kN, std::size_t... kQ>
constexpr std::array<Vec<kN>, sizeof...(kQ)> WeightVectors(std::index_sequence<kQ...>) {
  return {LaneValues<kN>(1u << (static_cast<std::size_t>(kN) * kQ), true,
                         std::make_index_sequence<static_cast<std::size_t>(kN)>{})...};
}
template <int kN>
constexpr std::array<Vec<kN>, static_cast<std::size_t>(32 / kN)> kWeights =
    WeightVectors<kN>(std::make_index_sequence<static_cast<std::size_t>(32 / kN)>{});

/// 2^24 / n for the interpolation step, n = 1..128 (n = 0 is never used).
constexpr std::array<int64_t, 129> kInverse24 = [] {
  std::array<int64_t, 129> a{};
  for (std::size_t n = 1; n < a.size(); ++n) a[n] = (int64_t{1} << 24) / static_cast<int64_t>(n);
  return a;
}();

/// Cells of slack before the first and after the last plane of the LC-Harris surface, for the
/// vector loads that straddle a window's rows.
constexpr std::size_t kSurfaceMargin = 16;

/// Largest arrival index stored before the surface is renumbered.
constexpr int32_t kStampLimit = std::numeric_limits<int32_t>::max() - 1;

/// A 32-cell mask word (bit q kN + l for lane l of vector q >= t, i.e. > t - 1), portably: the
/// compare results select bit weights, which are OR-ed together.
struct PortableOps {
  template <class V>
  static NOCTUA_LC_INLINE uint32_t MaskWord(const V* v, int n, const V& t_minus_1) {
    constexpr int kN = static_cast<int>(sizeof(V) / sizeof(int32_t));
    static_assert(kN == 4 || kN == 8);
    V m = (v[0] > t_minus_1) & kWeights<kN>[0];
    for (int q = 1; q < n; ++q) m |= (v[q] > t_minus_1) & kWeights<kN>[static_cast<std::size_t>(q)];
    return static_cast<uint32_t>(Fold(m, OrOp{}));
  }
};

#if NOCTUA_LC_AVX2
/// The same word with AVX2: compares packed to bytes (within 128-bit lanes), the dwords put back
/// in order, one byte movemask.
struct Avx2Ops {
  __attribute__((target("avx2"))) static inline uint32_t MaskWord(const V8* v, int n,
                                                                  const V8& t_minus_1) {
    const __m256i t = std::bit_cast<__m256i>(t_minus_1);
    const __m256i zero = _mm256_setzero_si256();
    const __m256i c0 = _mm256_cmpgt_epi32(std::bit_cast<__m256i>(v[0]), t);
    const __m256i c1 = n > 1 ? _mm256_cmpgt_epi32(std::bit_cast<__m256i>(v[1]), t) : zero;
    const __m256i c2 = n > 2 ? _mm256_cmpgt_epi32(std::bit_cast<__m256i>(v[2]), t) : zero;
    const __m256i c3 = n > 3 ? _mm256_cmpgt_epi32(std::bit_cast<__m256i>(v[3]), t) : zero;
    const __m256i bytes =
        _mm256_packs_epi16(_mm256_packs_epi32(c0, c1), _mm256_packs_epi32(c2, c3));
    const __m256i ordered =
        _mm256_permutevar8x32_epi32(bytes, _mm256_setr_epi32(0, 4, 1, 5, 2, 6, 3, 7));
    return static_cast<uint32_t>(_mm256_movemask_epi8(ordered));
  }
};
#endif

/// A window's arrival indices in row-major order (cell r * kW + c), kN per vector, cells past the
/// last one 0; the operations a selection needs. WordOps builds the 32-cell mask words.
template <int kW, int kN, class WordOps>
struct Cells {
  using V = Vec<kN>;
  static constexpr int kCells = kW * kW;
  static constexpr int kVec = (kCells + kN - 1) / kN;
  static constexpr int kPerWord = 32 / kN;
  static constexpr int kWords = (kCells + 31) / 32;
  static constexpr std::size_t kVecZ = static_cast<std::size_t>(kVec);

  V v[kVecZ];

  /// Vector i of the window whose top-left cell is at p (rows `stride` apart). With kN <= kW + 1
  /// its cells come from at most two rows: one unaligned load from each, blended. The loads may
  /// read up to 8 cells before a row's window and 15 after its start; the surface keeps a margin
  /// of kSurfaceMargin cells around its planes for that.
  template <int kI>
  static NOCTUA_LC_INLINE V Vector(const int32_t* p, std::ptrdiff_t stride) noexcept {
    constexpr int kFirst = kN * kI;
    constexpr int kRow = kFirst / kW;
    constexpr int kCol = kFirst % kW;
    constexpr int kFromFirstRow = kW - kCol < kN ? kW - kCol : kN;
    constexpr int kValid = kCells - kFirst < kN ? kCells - kFirst : kN;
    V x = LoadVec<kN>(p + kRow * stride + kCol);
    if constexpr (kFromFirstRow < kN && kRow + 1 < kW) {
      const V next = LoadVec<kN>(p + (kRow + 1) * stride - kFromFirstRow);
      x = kLanes<kN> < kFromFirstRow ? x : next;
    }
    if constexpr (kValid < kN) x = kLanes<kN> < kValid ? x : V{};
    return x;
  }

  template <std::size_t... kI>
  NOCTUA_LC_INLINE void LoadVectors(const int32_t* p, std::ptrdiff_t stride,
                                    std::index_sequence<kI...>) noexcept {
    ((v[kI] = Vector<static_cast<int>(kI)>(p, stride)), ...);
  }

  /// Loads the window whose top-left cell is at p.
  NOCTUA_LC_INLINE void Load(const int32_t* p, std::ptrdiff_t stride) noexcept {
    if constexpr (kN <= kW + 1) {
      LoadVectors(p, stride, std::make_index_sequence<kVecZ>{});
    } else {
      alignas(32) int32_t buf[static_cast<std::size_t>(kN) * kVecZ] = {};
      for (int r = 0; r < kW; ++r) std::memcpy(buf + r * kW, p + r * stride, sizeof(int32_t) * kW);
      for (std::size_t i = 0; i < kVecZ; ++i)
        v[i] = LoadVec<kN>(buf + static_cast<std::size_t>(kN) * i);
    }
  }

  /// Sets the centre cell (kW / 2, kW / 2).
  NOCTUA_LC_INLINE void SetCentre(int32_t value) noexcept {
    constexpr int kCentre = kW / 2 * kW + kW / 2;
    v[kCentre / kN][kCentre % kN] = value;
  }

  /// Cells whose arrival index is >= t, as a bit set (its popcount is their count).
  NOCTUA_LC_INLINE Bits128 Mask(int32_t t) const noexcept {
    const V t1 = Splat<kN>(t - 1);
    uint32_t w[4] = {0, 0, 0, 0};
    for (int j = 0; j < kWords; ++j) {
      w[j] = WordOps::MaskWord(v + kPerWord * j, std::min(kPerWord, kVec - kPerWord * j), t1);
    }
    return {w[0] | (uint64_t{w[1]} << 32), w[2] | (uint64_t{w[3]} << 32)};
  }

  /// Smallest arrival index >= t among the cells (INT32_MAX if none).
  NOCTUA_LC_INLINE int32_t MinAtLeast(int32_t t) const noexcept {
    const V t1 = Splat<kN>(t - 1);
    const V none = Splat<kN>(std::numeric_limits<int32_t>::max());
    V part[kVecZ];
    for (std::size_t i = 0; i < kVecZ; ++i) part[i] = v[i] > t1 ? v[i] : none;
    for (std::size_t n = kVecZ; n > 1; n = (n + 1) / 2) {
      for (std::size_t i = 0; i < n / 2; ++i) part[i] = Min(part[i], part[i + (n + 1) / 2]);
    }
    return Fold(part[0], MinOp{});
  }

  /// Largest arrival index < t among the cells (0 if none).
  NOCTUA_LC_INLINE int32_t MaxBelow(int32_t t) const noexcept {
    const V tv = Splat<kN>(t);
    V part[kVecZ];
    for (std::size_t i = 0; i < kVecZ; ++i) part[i] = v[i] < tv ? v[i] : V{};
    for (std::size_t n = kVecZ; n > 1; n = (n + 1) / 2) {
      for (std::size_t i = 0; i < n / 2; ++i) part[i] = Max(part[i], part[i + (n + 1) / 2]);
    }
    return Fold(part[0], MaxOp{});
  }
};

#if NOCTUA_LC_AVX2
/// The AVX2 window: the 32-bit cells, and the cells' ages (stamp - index) saturated to 16 bits,
/// two vectors of cells packed into one, so that compares and reductions handle 16 cells at a
/// time. A threshold T >= floor = max(1, stamp - 32766) has an age limit stamp - T <= 32766 and
/// is answered exactly from the ages (unfired cells have age stamp > stamp - T, older ones
/// saturate at 32767); lower thresholds use the 32-bit cells.
template <int kW>
struct Avx2Cells {
  using Wide = Cells<kW, 8, Avx2Ops>;
  static constexpr int kPacked = (Wide::kVec + 1) / 2;
  static constexpr int kWords = Wide::kWords;
  static constexpr std::size_t kPackedZ = static_cast<std::size_t>(kPacked);
  static constexpr int32_t kOldest = 32766;

  Wide wide;
  __m256i age[kPackedZ];
  int32_t stamp = 0;
  int32_t floor = 1;

  /// Vector kI of the 32-bit cells as in Cells::Vector, blended with an immediate mask.
  template <int kI>
  __attribute__((target("avx2"))) static inline __m256i Vector(const int32_t* p,
                                                               std::ptrdiff_t stride) noexcept {
    constexpr int kCells = kW * kW;
    constexpr int kFirst = 8 * kI;
    constexpr int kRow = kFirst / kW;
    constexpr int kCol = kFirst % kW;
    constexpr int kFromFirstRow = kW - kCol < 8 ? kW - kCol : 8;
    constexpr int kValid = kCells - kFirst < 8 ? kCells - kFirst : 8;
    __m256i x = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + kRow * stride + kCol));
    if constexpr (kFromFirstRow < 8 && kRow + 1 < kW) {
      const __m256i next = _mm256_loadu_si256(
          reinterpret_cast<const __m256i*>(p + (kRow + 1) * stride - kFromFirstRow));
      x = _mm256_blend_epi32(x, next, (0xFF << kFromFirstRow) & 0xFF);
    }
    if constexpr (kValid < 8) {
      x = _mm256_blend_epi32(x, _mm256_setzero_si256(), (0xFF << kValid) & 0xFF);
    }
    return x;
  }

  template <std::size_t... kI>
  __attribute__((target("avx2"))) inline void LoadVectors(const int32_t* p, std::ptrdiff_t stride,
                                                          std::index_sequence<kI...>) noexcept {
    ((wide.v[kI] = std::bit_cast<V8>(Vector<static_cast<int>(kI)>(p, stride))), ...);
  }

  __attribute__((target("avx2"))) inline void Load(const int32_t* p,
                                                   std::ptrdiff_t stride) noexcept {
    if constexpr (kW >= 7) {
      LoadVectors(p, stride, std::make_index_sequence<static_cast<std::size_t>(Wide::kVec)>{});
    } else {
      wide.Load(p, stride);
    }
  }

  /// Sets the centre cell (the event's own stamp) and builds the ages relative to it.
  __attribute__((target("avx2"))) inline void SetCentre(int32_t value) noexcept {
    wide.SetCentre(value);
    stamp = value;
    floor = std::max(1, value - kOldest);
    const __m256i s = _mm256_set1_epi32(value);
    const __m256i old = _mm256_set1_epi32(kOldest + 1);
    for (int j = 0; j < kPacked; ++j) {
      const __m256i a = _mm256_sub_epi32(s, std::bit_cast<__m256i>(wide.v[2 * j]));
      const __m256i b = 2 * j + 1 < Wide::kVec
                            ? _mm256_sub_epi32(s, std::bit_cast<__m256i>(wide.v[2 * j + 1]))
                            : old;
      // Signed saturation: ages >= 32767 (and unfired cells, past the first 32767 events)
      // become 32767. Lanes interleave per 128-bit half, undone in Mask.
      age[j] = _mm256_packs_epi32(a, b);
    }
  }

  __attribute__((target("avx2"))) inline Bits128 Mask(int32_t t) const noexcept {
    if (t < floor) return wide.Mask(t);
    const __m256i limit = _mm256_set1_epi16(static_cast<int16_t>(stamp - t + 1));
    const __m256i order = _mm256_setr_epi32(0, 4, 1, 5, 2, 6, 3, 7);
    uint32_t w[4] = {0, 0, 0, 0};
    for (int j = 0; j < kWords; ++j) {
      // age <= stamp - t, i.e. index >= t; packing the two halves of a word to bytes puts the
      // cells in the same order as Avx2Ops::MaskWord, undone by the same permutation.
      const __m256i c0 = _mm256_cmpgt_epi16(limit, age[2 * j]);
      const __m256i c1 =
          2 * j + 1 < kPacked ? _mm256_cmpgt_epi16(limit, age[2 * j + 1]) : _mm256_setzero_si256();
      const __m256i bytes = _mm256_permutevar8x32_epi32(_mm256_packs_epi16(c0, c1), order);
      w[j] = static_cast<uint32_t>(_mm256_movemask_epi8(bytes));
    }
    return {w[0] | (uint64_t{w[1]} << 32), w[2] | (uint64_t{w[3]} << 32)};
  }

  /// Smallest index >= t: the stamp minus the largest age <= stamp - t.
  __attribute__((target("avx2"))) inline int32_t MinAtLeast(int32_t t) const noexcept {
    if (t < floor) return wide.MinAtLeast(t);
    const __m256i limit = _mm256_set1_epi16(static_cast<int16_t>(stamp - t + 1));
    __m256i best = _mm256_set1_epi16(-1);
    for (int j = 0; j < kPacked; ++j) {
      const __m256i in = _mm256_cmpgt_epi16(limit, age[j]);
      best =
          _mm256_max_epi16(best, _mm256_or_si256(_mm256_and_si256(in, age[j]),
                                                 _mm256_andnot_si256(in, _mm256_set1_epi16(-1))));
    }
    const int oldest = MaxLanes16(best);
    return oldest < 0 ? std::numeric_limits<int32_t>::max() : stamp - oldest;
  }

  /// Largest index < t: the stamp minus the smallest age > stamp - t, when that age is exact.
  __attribute__((target("avx2"))) inline int32_t MaxBelow(int32_t t) const noexcept {
    if (t < floor) return wide.MaxBelow(t);
    const __m256i limit = _mm256_set1_epi16(static_cast<int16_t>(stamp - t));
    __m256i best = _mm256_set1_epi16(kOldest + 1);
    for (int j = 0; j < kPacked; ++j) {
      best = _mm256_min_epi16(
          best, _mm256_or_si256(_mm256_and_si256(_mm256_cmpgt_epi16(age[j], limit), age[j]),
                                _mm256_andnot_si256(_mm256_cmpgt_epi16(age[j], limit),
                                                    _mm256_set1_epi16(kOldest + 1))));
    }
    const int youngest = MinLanes16(best);
    return youngest > kOldest ? wide.MaxBelow(t) : stamp - youngest;
  }

  __attribute__((target("avx2"))) static inline int MaxLanes16(__m256i v) noexcept {
    __m128i m = _mm_max_epi16(_mm256_castsi256_si128(v), _mm256_extracti128_si256(v, 1));
    m = _mm_max_epi16(m, _mm_shuffle_epi32(m, 0x4E));
    m = _mm_max_epi16(m, _mm_shuffle_epi32(m, 0xB1));
    m = _mm_max_epi16(m, _mm_shufflelo_epi16(m, 0xB1));
    return static_cast<int16_t>(_mm_extract_epi16(m, 0));
  }
  __attribute__((target("avx2"))) static inline int MinLanes16(__m256i v) noexcept {
    __m128i m = _mm_min_epi16(_mm256_castsi256_si128(v), _mm256_extracti128_si256(v, 1));
    m = _mm_min_epi16(m, _mm_shuffle_epi32(m, 0x4E));
    m = _mm_min_epi16(m, _mm_shuffle_epi32(m, 0xB1));
    m = _mm_min_epi16(m, _mm_shufflelo_epi16(m, 0xB1));
    return static_cast<int16_t>(_mm_extract_epi16(m, 0));
  }
};
#endif

}  // namespace

/// The LC-Harris per-event kernel for a side-kW window, one score and one set of vector
/// operations (Ops).
template <int kW, LcScore kScore>
struct LcKernel {
  static constexpr int kHalf = kW / 2;
  static constexpr int kCells = kW * kW;
  /// Pairs (c, c + 1) within a row: where a horizontal difference is defined.
  static constexpr Bits128 kHorizontal = RectMask(kW, kW - 1, kW);
  /// Pairs (r, r + 1) within a column: where a vertical difference is defined.
  static constexpr Bits128 kVertical = RectMask(kW, kW, kW - 1);
  /// Top-left corners of the 2x2 blocks.
  static constexpr Bits128 kBlocks = RectMask(kW, kW - 1, kW - 1);

  /// One event between its two halves: Prepare (surface updated, window loaded, first bracket)
  /// and Finish (bracket refined, patch scored).
  template <class C>
  struct Pending {
    C cells;
    int32_t* guess = nullptr;
    int64_t lo = 0;  ///< Bracket [lo, hi): flo >= recent cells are >= lo, fhi < recent >= hi.
    int64_t hi = 0;
    int flo = 0;
    int fhi = 0;
    Bits128 mlo;  ///< The cells >= lo.
    bool scorable = false;
  };

  /// The selection's first bracket: the counts at the guess g and at two probes a fifth of its
  /// age to either side (computed independently) give [lo, hi) with counts flo >= recent > fhi;
  /// the count of all fired cells is needed only when no probe reaches `recent`. False when fewer
  /// than `recent` cells have fired.
  template <class C>
  static NOCTUA_LC_INLINE bool Bracket(Pending<C>& p, int recent, int32_t stamp,
                                       int32_t g) noexcept {
    p.lo = 0;
    p.hi = int64_t{stamp} + 1;  // nothing is newer than the event itself
    p.flo = 0;
    p.fhi = 0;
    if (g > 1) {
      const int32_t spread = (stamp - g) / 5;
      const int32_t probes[3] = {std::max(g - spread, 1), g, g + spread};
      Bits128 masks[3];
      for (int i = 0; i < 3; ++i) masks[i] = p.cells.Mask(probes[i]);
      for (int i = 0; i < 3; ++i) {  // increasing thresholds, non-increasing counts
        const int n = Popcount(masks[i]);
        if (n >= recent) {
          p.lo = probes[i];
          p.flo = n;
          p.mlo = masks[i];
        } else if (probes[i] < p.hi) {
          p.hi = probes[i];
          p.fhi = n;
        }
      }
    }
    if (p.lo == 0) {
      p.mlo = p.cells.Mask(1);
      p.flo = Popcount(p.mlo);
      if (p.flo < recent) return false;
      p.lo = 1;
    }
    return true;
  }

  /// The bit set of the `recent` newest cells, i.e. of the cells >= T for the T at which exactly
  /// `recent` cells are >= T, from the first bracket. The bracket shrinks by interpolation on the
  /// count (bisection when a step does not halve it); within two cells of the target at lo, or
  /// one at hi, it steps cell by cell instead: the smallest index >= lo leaves, or the largest
  /// index < hi joins. Sets threshold to T.
  template <class C>
  static NOCTUA_LC_INLINE Bits128 Refine(const Pending<C>& p, int recent,
                                         int32_t& threshold) noexcept {
    const C& cells = p.cells;
    int64_t lo = p.lo;
    int64_t hi = p.hi;
    int flo = p.flo;
    int fhi = p.fhi;
    Bits128 mlo = p.mlo;
    bool mask_current = true;  // mlo is the set of cells >= lo
    bool bisect = false;
    while (flo != recent && hi - lo > 1) {
      if (flo - recent <= 2) {
        lo = int64_t{cells.MinAtLeast(static_cast<int32_t>(lo))} + 1;
        --flo;
        mask_current = false;
        continue;
      }
      if (recent - fhi <= 1) {
        hi = cells.MaxBelow(static_cast<int32_t>(hi));
        ++fhi;
        if (fhi == recent) {
          lo = hi;
          flo = recent;
          mask_current = false;
        }
        continue;
      }
      const int64_t width = hi - lo;
      // lo + width * (flo - recent) / (flo - fhi), with 1 / (flo - fhi) in 24-bit fixed point.
      int64_t t =
          bisect
              ? lo + width / 2
              : lo + ((width * (flo - recent) * kInverse24[static_cast<std::size_t>(flo - fhi)]) >>
                      24);
      t = std::clamp(t, lo + 1, hi - 1);
      const Bits128 m = cells.Mask(static_cast<int32_t>(t));
      const int n = Popcount(m);
      if (n >= recent) {
        lo = t;
        flo = n;
        mlo = m;
        mask_current = true;
      } else {
        hi = t;
        fhi = n;
      }
      bisect = 2 * (hi - lo) > width;
    }
    // Arrival indices are distinct, so the loop ends with flo == recent; hi - lo == 1 with more
    // cells would need ties, and then every tied cell is kept.
    threshold = static_cast<int32_t>(lo);
    return mask_current ? mlo : cells.Mask(threshold);
  }

  static NOCTUA_LC_INLINE double PatchScore(Bits128 m, double k, int max_transitions) noexcept {
    // The paper's gradients: forward differences, |Ix| and |Iy| are 1 where neighbours differ.
    const int ix = Popcount((m ^ Shr(m, 1)) & kHorizontal);
    const int iy = Popcount((m ^ Shr(m, kW)) & kVertical);
    if constexpr (kScore == LcScore::kPaperLiteral) {
      (void)k;
      (void)max_transitions;
      return static_cast<double>(ix) * static_cast<double>(iy);
    } else {
      // 2x2 block with a = (c, r), b = (c + 1, r), c = (c, r + 1), d = (c + 1, r + 1):
      // Ix = b + d - a - c, Iy = c + d - a - b. Blocks with one (or three) set cells have
      // Ix^2 = Iy^2 = 1 and Ix*Iy = +1 when the odd cell is a or d, -1 when it is b or c; two set
      // cells side by side give Ix^2 = 4 (left/right) or Iy^2 = 4 (top/bottom); the rest give 0.
      const Bits128 a = m;
      const Bits128 b = Shr(m, 1);
      const Bits128 c = Shr(m, kW);
      const Bits128 d = Shr(m, kW + 1);
      const Bits128 ab = a ^ b;
      const Bits128 cd = c ^ d;
      const Bits128 ac = a ^ c;
      const Bits128 bd = b ^ d;
      const Bits128 odd = (ab ^ cd) & kBlocks;
      const int n_odd = Popcount(odd);
      const int n_main = Popcount(odd & (a ^ d));
      const int n_side_by_side = Popcount(ab & ~(ac | bd) & kBlocks);
      const int n_stacked = Popcount(ac & ~(ab | cd) & kBlocks);
      const int64_t sxx = n_odd + 4 * n_side_by_side;
      const int64_t syy = n_odd + 4 * n_stacked;
      const int64_t sxy = 2 * n_main - n_odd;
      const auto trace = static_cast<double>(sxx + syy);
      const double harris = static_cast<double>(sxx * syy - sxy * sxy) - k * trace * trace;
      // A scattered patch (isolated old pixels rather than an edge or a corner) has a long
      // boundary: it is rejected, as its isotropic tensor could look like a corner.
      return ix + iy > max_transitions ? kNoCornerScore : harris;
    }
  }

  [[gnu::noinline, gnu::cold]] static void Compact(LcHarris& d) { d.CompactStamps(); }

  /// The first half of an event: the surface updated, and for a scorable event the window loaded
  /// and the first bracket found.
  template <class C>
  static NOCTUA_LC_INLINE void Prepare(LcHarris& d, const Event& e, Pending<C>& p) noexcept {
    p.scorable = false;
    const Resolution res = d.resolution_;
    if (!res.Contains(e)) return;
    const std::size_t plane = d.params_.per_polarity && e.on ? 1 : 0;
    int32_t* surface = d.surface_.data() + kSurfaceMargin + plane * d.plane_cells_;
    if (d.next_stamp_ >= kStampLimit) Compact(d);
    const int32_t stamp = d.next_stamp_++;
    const int x = e.x;
    const int y = e.y;
    int32_t& own = surface[static_cast<std::size_t>(y) * static_cast<std::size_t>(res.width) +
                           static_cast<std::size_t>(x)];
    if (x < kHalf || y < kHalf || x >= res.width - kHalf || y >= res.height - kHalf) {
      own = stamp;
      return;
    }
    // The window is loaded before the event's own stamp is stored and the centre cell set in the
    // registers: a vector load over a just-stored cell would wait for the store to commit.
    p.cells.Load(surface + static_cast<std::ptrdiff_t>(y - kHalf) * res.width + (x - kHalf),
                 res.width);
    own = stamp;
    p.cells.SetCentre(stamp);
    p.guess = &d.guess_[plane * d.plane_blocks_ +
                        static_cast<std::size_t>(y >> d.block_shift_) *
                            static_cast<std::size_t>(d.blocks_x_) +
                        static_cast<std::size_t>(x >> d.block_shift_)];
    const int32_t g = *p.guess > 1 && *p.guess <= stamp ? *p.guess : 1;
    p.scorable = Bracket(p, d.params_.recent, stamp, g);
  }

  /// The second half: the selection finished and the patch scored.
  template <class C>
  static NOCTUA_LC_INLINE double Finish(LcHarris& d, const Pending<C>& p) noexcept {
    if (!p.scorable) return kNoCornerScore;
    int32_t t = 1;
    const Bits128 m = Refine(p, d.params_.recent, t);
    *p.guess = t;
    d.patch_lo_ = m.lo;
    d.patch_hi_ = m.hi;
    d.has_patch_ = true;
    return PatchScore(m, d.params_.corrected_k, d.params_.corrected_max_transitions);
  }

  template <class C>
  static NOCTUA_LC_INLINE double ScoreBody(LcHarris& d, const Event& e) noexcept {
    Pending<C> p;
    Prepare(d, e, p);
    return Finish(d, p);
  }

  /// Scores in[i] into scores[i], or appends the corners of in to corners.
  template <class C>
  static NOCTUA_LC_INLINE void BatchBody(LcHarris& d, EventSpan in, std::vector<Event>* corners,
                                         double* scores) {
    if (scores != nullptr) {
      for (std::size_t i = 0; i < in.size(); ++i) scores[i] = ScoreBody<C>(d, in[i]);
    } else {
      const double threshold = d.threshold_;
      for (const Event& e : in) {
        if (ScoreBody<C>(d, e) > threshold) corners->push_back(e);
      }
    }
  }

  static double ScoreOne(LcHarris& d, const Event& e) noexcept {
    return ScoreBody<Cells<kW, 4, PortableOps>>(d, e);
  }
  static void Batch(LcHarris& d, EventSpan in, std::vector<Event>* corners, double* scores) {
    BatchBody<Cells<kW, 4, PortableOps>>(d, in, corners, scores);
  }
#if NOCTUA_LC_AVX2
  NOCTUA_LC_TARGET_AVX2 static double ScoreOneAvx2(LcHarris& d, const Event& e) noexcept {
    return ScoreBody<Avx2Cells<kW>>(d, e);
  }
  NOCTUA_LC_TARGET_AVX2 static void BatchAvx2(LcHarris& d, EventSpan in,
                                              std::vector<Event>* corners, double* scores) {
    BatchBody<Avx2Cells<kW>>(d, in, corners, scores);
  }
#endif
};

namespace {

/// The fastest kernel the CPU runs, no faster than the one asked for.
LcKernelIsa ChooseIsa(LcKernelIsa wanted) {
#if NOCTUA_LC_AVX2
  const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("popcnt");
  if (avx2 && wanted != LcKernelIsa::kPortable) return LcKernelIsa::kAvx2;
#else
  (void)wanted;
#endif
  return LcKernelIsa::kPortable;
}

template <int kW, LcScore kScore>
void PickKernel(LcKernelIsa isa, double (*&score)(LcHarris&, const Event&) noexcept,
                void (*&batch)(LcHarris&, EventSpan, std::vector<Event>*, double*)) {
  using K = LcKernel<kW, kScore>;
#if NOCTUA_LC_AVX2
  if (isa == LcKernelIsa::kAvx2) {
    score = &K::ScoreOneAvx2;
    batch = &K::BatchAvx2;
    return;
  }
#endif
  (void)isa;
  score = &K::ScoreOne;
  batch = &K::Batch;
}

template <LcScore kScore>
void PickWindow(int window, LcKernelIsa isa, double (*&score)(LcHarris&, const Event&) noexcept,
                void (*&batch)(LcHarris&, EventSpan, std::vector<Event>*, double*)) {
  switch (window) {
    case 3:
      return PickKernel<3, kScore>(isa, score, batch);
    case 5:
      return PickKernel<5, kScore>(isa, score, batch);
    case 7:
      return PickKernel<7, kScore>(isa, score, batch);
    case 9:
      return PickKernel<9, kScore>(isa, score, batch);
    default:
      return PickKernel<11, kScore>(isa, score, batch);
  }
}

}  // namespace

void LcHarris::Params::Validate() const {
  NOCTUA_THROW_UNLESS(
      window >= 3 && window <= 11 && window % 2 == 1,
      "lc_harris.window: expected an odd number of pixels in 3..11, got " << window);
  NOCTUA_THROW_UNLESS(recent >= 1 && recent <= window * window,
                      "lc_harris.recent: expected 1.." << window * window << " pixels for a "
                                                       << window << "x" << window << " patch, got "
                                                       << recent);
  NOCTUA_THROW_UNLESS(
      score == LcScore::kPaperLiteral || score == LcScore::kCorrected,
      "lc_harris.score: expected kPaperLiteral or kCorrected, got " << static_cast<int>(score));
  NOCTUA_THROW_UNLESS(!threshold.has_value() || std::isfinite(*threshold),
                      "lc_harris.threshold: expected a finite number, got " << *threshold);
  NOCTUA_THROW_UNLESS(corrected_k >= 0.0 && corrected_k <= 0.25,
                      "lc_harris.corrected_k: expected 0..0.25, got " << corrected_k);
  NOCTUA_THROW_UNLESS(
      corrected_max_transitions >= 0,
      "lc_harris.corrected_max_transitions: expected >= 0, got " << corrected_max_transitions);
}

double LcHarris::Params::EffectiveThreshold() const {
  if (threshold.has_value()) return *threshold;
  return score == LcScore::kPaperLiteral ? kDefaultLiteralThreshold : kDefaultCorrectedThreshold;
}

LcHarris::LcHarris(Resolution resolution) : LcHarris(resolution, Params{}) {}

LcHarris::LcHarris(Resolution resolution, const Params& params)
    : resolution_(resolution),
      params_(params),
      threshold_(params.EffectiveThreshold()),
      score_fn_(nullptr),
      batch_fn_(nullptr) {
  params_.Validate();
  NOCTUA_THROW_UNLESS(resolution.valid() && resolution.width <= 65536 && resolution.height <= 65536,
                      "lc_harris: invalid sensor size " << resolution.ToString());
  const std::size_t planes = params_.per_polarity ? 2 : 1;
  plane_cells_ = resolution.pixels();
  blocks_x_ = (resolution.width + (1 << block_shift_) - 1) >> block_shift_;
  const int blocks_y = (resolution.height + (1 << block_shift_) - 1) >> block_shift_;
  plane_blocks_ = static_cast<std::size_t>(blocks_x_) * static_cast<std::size_t>(blocks_y);
  surface_.assign(planes * plane_cells_ + 2 * kSurfaceMargin, 0);
  guess_.assign(planes * plane_blocks_, 0);
  compact_scratch_.reserve(surface_.size());
  kernel_ = ChooseIsa(params_.kernel);
  if (params_.score == LcScore::kPaperLiteral) {
    PickWindow<LcScore::kPaperLiteral>(params_.window, kernel_, score_fn_, batch_fn_);
  } else {
    PickWindow<LcScore::kCorrected>(params_.window, kernel_, score_fn_, batch_fn_);
  }
}

double LcHarris::Score(const Event& e) noexcept { return score_fn_(*this, e); }

void LcHarris::Process(EventSpan in, std::vector<Event>& corners) {
  const auto start = SteadyClock::now();
  const std::size_t before = corners.size();
  batch_fn_(*this, in, &corners, nullptr);
  counters_.events_in += in.size();
  counters_.events_out += corners.size() - before;
  counters_.seconds += SecondsSince(start);
}

void LcHarris::ScoreAll(EventSpan in, std::vector<double>& scores) {
  const auto start = SteadyClock::now();
  scores.resize(in.size());
  batch_fn_(*this, in, nullptr, scores.data());
  uint64_t corners = 0;
  for (double s : scores) corners += s > threshold_ ? 1 : 0;
  counters_.events_in += in.size();
  counters_.events_out += corners;
  counters_.seconds += SecondsSince(start);
}

void LcHarris::Reset() {
  std::fill(surface_.begin(), surface_.end(), 0);
  std::fill(guess_.begin(), guess_.end(), 0);
  next_stamp_ = 1;
  patch_lo_ = 0;
  patch_hi_ = 0;
  has_patch_ = false;
  counters_ = {};
}

void LcHarris::CompactStamps() {
  // Ranks replace the stamps: the order of all stored stamps, and so every selection, is kept.
  // The scratch buffer was sized at construction, so this allocates nothing.
  std::vector<int32_t>& sorted = compact_scratch_;
  sorted.clear();
  for (int32_t v : surface_) {
    if (v > 0) sorted.push_back(v);
  }
  std::sort(sorted.begin(), sorted.end());
  sorted.erase(std::unique(sorted.begin(), sorted.end()), sorted.end());
  auto rank = [&sorted](int32_t v) {
    // One plus the number of stored stamps below v: counts of cells >= v are unchanged.
    return static_cast<int32_t>(std::lower_bound(sorted.begin(), sorted.end(), v) -
                                sorted.begin()) +
           1;
  };
  for (int32_t& v : surface_) {
    if (v > 0) v = rank(v);
  }
  for (int32_t& g : guess_) {
    if (g > 0) g = rank(g);
  }
  next_stamp_ = static_cast<int32_t>(sorted.size()) + 1;
}

BinaryPatch LcHarris::last_patch() const {
  BinaryPatch p;
  if (!has_patch_) return p;
  const int w = params_.window;
  p.size = w;
  for (int r = 0; r < w; ++r) {
    uint32_t bits = 0;
    for (int c = 0; c < w; ++c) {
      const int bit = r * w + c;
      const uint64_t word = bit < 64 ? patch_lo_ : patch_hi_;
      if (((word >> (bit & 63)) & 1u) != 0) bits |= 1u << c;
    }
    p.rows[static_cast<std::size_t>(r)] = static_cast<uint16_t>(bits);
  }
  return p;
}

// ---------------------------------------------------------------------------------------------
// eHarris

void EHarris::Params::Validate() const {
  NOCTUA_THROW_UNLESS(window >= 5 && window <= 15 && window % 2 == 1,
                      "eharris.window: expected an odd number of pixels in 5..15, got " << window);
  NOCTUA_THROW_UNLESS(recent >= 1 && recent <= window * window,
                      "eharris.recent: expected 1.." << window * window << " pixels for a "
                                                     << window << "x" << window << " patch, got "
                                                     << recent);
  NOCTUA_THROW_UNLESS(
      sobel >= 3 && sobel <= window && sobel % 2 == 1,
      "eharris.sobel: expected an odd kernel side in 3.." << window << ", got " << sobel);
  NOCTUA_THROW_UNLESS(std::isfinite(sigma) && sigma > 0.0,
                      "eharris.sigma: expected a positive number of pixels, got " << sigma);
  NOCTUA_THROW_UNLESS(std::isfinite(k) && k >= 0.0 && k <= 0.25,
                      "eharris.k: expected 0..0.25, got " << k);
  NOCTUA_THROW_UNLESS(std::isfinite(threshold),
                      "eharris.threshold: expected a finite number, got " << threshold);
}

namespace {

double Binomial(int n, int k) {
  if (k < 0 || k > n) return 0.0;
  double b = 1.0;
  for (int i = 1; i <= k; ++i) b = b * static_cast<double>(n - k + i) / static_cast<double>(i);
  return b;
}

}  // namespace

EHarris::EHarris(Resolution resolution) : EHarris(resolution, Params{}) {}

EHarris::EHarris(Resolution resolution, const Params& params)
    : resolution_(resolution),
      params_(params),
      half_(params.window / 2),
      grad_(params.window - params.sobel + 1) {
  params_.Validate();
  NOCTUA_THROW_UNLESS(resolution.valid(), "eharris: invalid sensor size " << resolution.ToString());
  const std::size_t planes = params_.per_polarity ? 2 : 1;
  plane_cells_ = resolution.pixels();
  surface_.assign(planes * plane_cells_, 0);

  // Sobel kernel of side n: binomial smoothing across, binomial difference along, the largest
  // coefficient scaled to 1 (Vasco et al.; the same construction as the reference code).
  const int n = params_.sobel;
  const auto un = static_cast<std::size_t>(n);
  sobel_x_.assign(un * un, 0.0);
  double largest = 0.0;
  for (int i = 0; i < n; ++i) {
    const double smooth = Binomial(n - 1, i);
    for (int j = 0; j < n; ++j) {
      const double diff = Binomial(n - 2, j) - Binomial(n - 2, j - 1);
      const double v = smooth * diff;
      sobel_x_[static_cast<std::size_t>(i * n + j)] = v;
      largest = std::max(largest, v);
    }
  }
  for (double& v : sobel_x_) v /= largest;

  const auto ug = static_cast<std::size_t>(grad_);
  gauss_.assign(ug * ug, 0.0);
  const double centre = (grad_ - 1) / 2.0;
  double sum = 0.0;
  for (int i = 0; i < grad_; ++i) {
    for (int j = 0; j < grad_; ++j) {
      const double di = i - centre;
      const double dj = j - centre;
      const double g = std::exp(-(di * di + dj * dj) / (2.0 * params_.sigma * params_.sigma));
      gauss_[static_cast<std::size_t>(i * grad_ + j)] = g;
      sum += g;
    }
  }
  for (double& g : gauss_) g /= sum;

  const auto cells = static_cast<std::size_t>(params_.window * params_.window);
  window_.assign(cells, 0);
  sorted_.assign(cells, 0);
  image_.assign(cells, 0.0);
}

double EHarris::Score(const Event& e) noexcept {
  if (!resolution_.Contains(e)) return kNoCornerScore;
  const std::size_t plane = params_.per_polarity && e.on ? 1 : 0;
  int64_t* surface = surface_.data() + plane * plane_cells_;
  const int width = resolution_.width;
  const int x = e.x;
  const int y = e.y;
  surface[static_cast<std::size_t>(y * width + x)] = next_stamp_++;
  if (x < half_ || y < half_ || x >= width - half_ || y >= resolution_.height - half_) {
    return kNoCornerScore;
  }

  // The window's stamps, row by row; the recent-th largest is the selection threshold.
  const int w = params_.window;
  int fired = 0;
  for (int r = 0; r < w; ++r) {
    const int64_t* row = surface + static_cast<std::ptrdiff_t>(y - half_ + r) * width + (x - half_);
    for (int c = 0; c < w; ++c) {
      const int64_t v = row[c];
      window_[static_cast<std::size_t>(r * w + c)] = v;
      fired += v > 0 ? 1 : 0;
    }
  }
  const int recent = params_.recent;
  if (fired < recent) return kNoCornerScore;
  std::copy(window_.begin(), window_.end(), sorted_.begin());
  std::nth_element(sorted_.begin(), sorted_.begin() + (recent - 1), sorted_.end(),
                   std::greater<int64_t>());
  const int64_t t = sorted_[static_cast<std::size_t>(recent - 1)];

  patch_.size = w;
  for (int r = 0; r < w; ++r) {
    uint32_t bits = 0;
    for (int c = 0; c < w; ++c) {
      const bool on = window_[static_cast<std::size_t>(r * w + c)] >= t;
      image_[static_cast<std::size_t>(r * w + c)] = on ? 1.0 : 0.0;
      bits |= on ? 1u << c : 0u;
    }
    patch_.rows[static_cast<std::size_t>(r)] = static_cast<uint16_t>(bits);
  }

  // Sobel gradients over the valid region, then the Gaussian-weighted structure tensor.
  const int n = params_.sobel;
  double a = 0.0;
  double b = 0.0;
  double d = 0.0;
  for (int gr = 0; gr < grad_; ++gr) {
    for (int gc = 0; gc < grad_; ++gc) {
      double sx = 0.0;
      double sy = 0.0;
      for (int i = 0; i < n; ++i) {
        const double* img = image_.data() + (gr + i) * w + gc;
        for (int j = 0; j < n; ++j) {
          sx += img[j] * sobel_x_[static_cast<std::size_t>(i * n + j)];
          sy += img[j] * sobel_x_[static_cast<std::size_t>(j * n + i)];
        }
      }
      const double g = gauss_[static_cast<std::size_t>(gr * grad_ + gc)];
      a += g * sx * sx;
      b += g * sx * sy;
      d += g * sy * sy;
    }
  }
  const double trace = a + d;
  return a * d - b * b - params_.k * trace * trace;
}

void EHarris::Process(EventSpan in, std::vector<Event>& corners) {
  const auto start = SteadyClock::now();
  const std::size_t before = corners.size();
  for (const Event& e : in) {
    if (IsCorner(e)) corners.push_back(e);
  }
  counters_.events_in += in.size();
  counters_.events_out += corners.size() - before;
  counters_.seconds += SecondsSince(start);
}

void EHarris::ScoreAll(EventSpan in, std::vector<double>& scores) {
  const auto start = SteadyClock::now();
  scores.resize(in.size());
  uint64_t corners = 0;
  for (std::size_t i = 0; i < in.size(); ++i) {
    scores[i] = Score(in[i]);
    corners += scores[i] > params_.threshold ? 1u : 0u;
  }
  counters_.events_in += in.size();
  counters_.events_out += corners;
  counters_.seconds += SecondsSince(start);
}

void EHarris::Reset() {
  std::fill(surface_.begin(), surface_.end(), 0);
  next_stamp_ = 1;
  patch_ = {};
  counters_ = {};
}

}  // namespace noctua
