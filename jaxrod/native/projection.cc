// The scaled Fourier projection onto discretely divergence-free fields (jaxrod.grid.project_hat):
//
//     out_c = w (g_c − d_c s),   s = (d_0 g_0 + d_1 g_1 + d_2 g_2) q,   w = (c_0 + c_1 t) / c_2,
//
// (q = 1/|d|², 0 where d = 0; w = 0 if c_2 = 0) for rfftn coefficients g of shape
// (batch..., 3, n, n, m), m = n/2 + 1, in one sweep over the coefficients. d_0 (n), d_1 (n), d_2 (m) are
// the real symbols of the central difference along the three axes, q and the table t are (n, n, m) and
// c (batch..., 3) holds the scale's coefficients: the Stokes solve's −1/(μλ) is t = −1/λ, c = (0, 1, μ).
// The scale is evaluated in the sweep, so that one depending on traced parameters costs no array operand
// of its own (in A/B runs a (n, n, m) scale written by an XLA loop just before the call made the whole
// Stokes solve 1.3–1.5× slower than a constant one).
//
// Leading batch dimensions (jax.vmap with vmap_method="expand_dims") are each 1 (broadcast) or the
// output's size. Blocks of rows (a row: the m coefficients of one (i, j) of one batch member) are shared
// out over XLA's intra-op thread pool. Compiled on first use by jaxrod/native/__init__.py; an XLA FFI
// handler (xla/ffi/api/ffi.h, shipped with jaxlib).

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <memory>
#include <thread>
#include <utility>
#include <vector>

#include "xla/ffi/api/ffi.h"

namespace ffi = xla::ffi;

// The row function is inlined into the cloned entry points, so that each clone's code is compiled for its
// instruction set (left out of line, it is compiled for the baseline only: SSE2 on x86-64).
#define JAXROD_INLINE inline __attribute__((always_inline))
#if defined(__x86_64__) && defined(__linux__) && defined(__GNUC__)
#define JAXROD_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define JAXROD_CLONES
#endif

namespace {

// Rows [r0, r1) of one batch member, each 2m reals (m interleaved complex numbers); `cs` is the distance
// between components in reals. Per row: w and q·w duplicated per real (`w2`, `qw2`), then s·w (`sw`),
// then the three output components, each a unit-stride loop that vectorizes. `buf` holds 8m reals, the
// last 2m of them d_2 duplicated per real (filled by the caller).
template <typename T>
JAXROD_INLINE void Rows(const T* g, const T* d0, const T* d1, const T* q, const T* t, const T* c, T* o,
                        int64_t n, int64_t m, int64_t r0, int64_t r1, int64_t cs, T* buf) {
  const T c0 = c[0], c1 = c[1], inv_c2 = c[2] != T(0) ? T(1) / c[2] : T(0);
  const int64_t m2 = 2 * m;
  T* w2 = buf;
  T* qw2 = buf + m2;
  T* sw = buf + 2 * m2;
  const T* dz = buf + 3 * m2;
  for (int64_t r = r0; r < r1; ++r) {
    const T da = d0[r / n], db = d1[r % n];
    const T* qr = q + r * m;
    const T* tr = t + r * m;
    for (int64_t k = 0; k < m; ++k) {
      const T wk = (c0 + c1 * tr[k]) * inv_c2;
      w2[2 * k] = w2[2 * k + 1] = wk;
      qw2[2 * k] = qw2[2 * k + 1] = qr[k] * wk;
    }
    const T* x0 = g + r * m2;
    const T* x1 = x0 + cs;
    const T* x2 = x1 + cs;
    for (int64_t j = 0; j < m2; ++j) sw[j] = (da * x0[j] + db * x1[j] + dz[j] * x2[j]) * qw2[j];
    T* y0 = o + r * m2;
    T* y1 = y0 + cs;
    T* y2 = y1 + cs;
    for (int64_t j = 0; j < m2; ++j) y0[j] = x0[j] * w2[j] - da * sw[j];
    for (int64_t j = 0; j < m2; ++j) y1[j] = x1[j] * w2[j] - db * sw[j];
    for (int64_t j = 0; j < m2; ++j) y2[j] = x2[j] * w2[j] - dz[j] * sw[j];
  }
}

JAXROD_CLONES void RowsF64(const double* g, const double* d0, const double* d1, const double* q,
                           const double* t, const double* c, double* o, int64_t n, int64_t m, int64_t r0,
                           int64_t r1, int64_t cs, double* buf) {
  Rows<double>(g, d0, d1, q, t, c, o, n, m, r0, r1, cs, buf);
}

JAXROD_CLONES void RowsF32(const float* g, const float* d0, const float* d1, const float* q, const float* t,
                           const float* c, float* o, int64_t n, int64_t m, int64_t r0, int64_t r1, int64_t cs,
                           float* buf) {
  Rows<float>(g, d0, d1, q, t, c, o, n, m, r0, r1, cs, buf);
}

inline void RowsT(const double* g, const double* d0, const double* d1, const double* q, const double* t,
                  const double* c, double* o, int64_t n, int64_t m, int64_t r0, int64_t r1, int64_t cs,
                  double* buf) {
  RowsF64(g, d0, d1, q, t, c, o, n, m, r0, r1, cs, buf);
}

inline void RowsT(const float* g, const float* d0, const float* d1, const float* q, const float* t,
                  const float* c, float* o, int64_t n, int64_t m, int64_t r0, int64_t r1, int64_t cs,
                  float* buf) {
  RowsF32(g, d0, d1, q, t, c, o, n, m, r0, r1, cs, buf);
}

// Element strides over the batch dimensions of an operand whose trailing `trailing` dimensions hold
// `block` elements (0 where its batch size is 1). False if its batch dimensions do not broadcast.
bool BatchStrides(ffi::Span<const int64_t> dims, int64_t trailing, const std::vector<int64_t>& batch,
                  int64_t block, std::vector<int64_t>* strides) {
  const int64_t nb = static_cast<int64_t>(dims.size()) - trailing;
  if (nb != static_cast<int64_t>(batch.size())) return false;
  strides->assign(nb, 0);
  int64_t s = block;
  for (int64_t a = nb - 1; a >= 0; --a) {
    if (dims[a] != 1 && dims[a] != batch[a]) return false;
    (*strides)[a] = dims[a] == 1 ? 0 : s;
    s *= dims[a];
  }
  return true;
}

struct Counters {
  std::atomic<int64_t> next{0};  // the next block to take
  std::atomic<int64_t> done{0};  // blocks finished
};

template <ffi::DataType CT, ffi::DataType RT>
ffi::Error Project(ffi::ThreadPool pool, ffi::Buffer<CT> g, ffi::Buffer<RT> d0, ffi::Buffer<RT> d1,
                   ffi::Buffer<RT> d2, ffi::Buffer<RT> q, ffi::Buffer<RT> t, ffi::Buffer<RT> c,
                   ffi::ResultBuffer<CT> out) {
  using T = ffi::NativeType<RT>;
  const auto od = out->dimensions();
  const int64_t rank = od.size();
  if (rank < 4 || od[rank - 4] != 3 || od[rank - 3] != od[rank - 2] || od[rank - 1] != od[rank - 3] / 2 + 1)
    return ffi::Error::InvalidArgument("jaxrod projection: the output must be (batch..., 3, n, n, n/2+1)");
  const int64_t n = od[rank - 3], m = od[rank - 1];
  const auto count = [](const auto& buffer) { return static_cast<int64_t>(buffer.element_count()); };
  if (count(d0) != n || count(d1) != n || count(d2) != m || count(q) != n * n * m)
    return ffi::Error::InvalidArgument("jaxrod projection: the symbol tables do not match the grid");
  const std::vector<int64_t> batch(od.begin(), od.end() - 4);
  const int64_t plane = n * n * m;  // complex coefficients per component
  std::vector<int64_t> gs, ts, cs;
  const auto cd = c.dimensions();
  if (cd.size() < 1 || cd[cd.size() - 1] != 3 || !BatchStrides(cd, 1, batch, 3, &cs) ||
      !BatchStrides(g.dimensions(), 4, batch, 3 * plane, &gs) ||
      !BatchStrides(t.dimensions(), 3, batch, plane, &ts))
    return ffi::Error::InvalidArgument("jaxrod projection: the operands' batch dimensions do not broadcast");
  int64_t nbatch = 1;
  for (int64_t b : batch) nbatch *= b;
  const int64_t nrows = n * n;

  // Blocks of rows of one batch member, about 8 per thread in all.
  const int64_t threads = std::max<int64_t>(1, pool.num_threads());
  const int64_t rows_per_block = std::max<int64_t>(1, std::min(nrows, nrows * nbatch / (8 * threads)));
  const int64_t blocks_per_member = (nrows + rows_per_block - 1) / rows_per_block;
  const int64_t nblocks = blocks_per_member * nbatch;

  const T* gp = reinterpret_cast<const T*>(g.typed_data());
  T* op = reinterpret_cast<T*>(out->typed_data());
  const T *D0 = d0.typed_data(), *D1 = d1.typed_data(), *D2 = d2.typed_data();
  const T *Q = q.typed_data(), *TT = t.typed_data(), *C = c.typed_data();
  auto counters = std::make_shared<Counters>();
  // A task takes blocks until none is left. A task that the pool starts late finds none and touches no
  // buffer, so the handler need only wait for the blocks that have been taken.
  auto work = [=]() {
    std::vector<T> buf;
    for (;;) {
      const int64_t blk = counters->next.fetch_add(1);
      if (blk >= nblocks) return;
      if (buf.empty()) {
        buf.resize(8 * m);
        for (int64_t k = 0; k < m; ++k) buf[6 * m + 2 * k] = buf[6 * m + 2 * k + 1] = D2[k];
      }
      const int64_t b = blk / blocks_per_member;
      int64_t goff = 0, toff = 0, coff = 0;
      for (int64_t a = static_cast<int64_t>(batch.size()) - 1, rest = b; a >= 0; --a) {
        const int64_t ia = rest % batch[a];
        rest /= batch[a];
        goff += ia * gs[a];
        toff += ia * ts[a];
        coff += ia * cs[a];
      }
      const int64_t r0 = (blk % blocks_per_member) * rows_per_block;
      const int64_t r1 = std::min(nrows, r0 + rows_per_block);
      RowsT(gp + 2 * goff, D0, D1, Q, TT + toff, C + coff, op + 2 * b * 3 * plane, n, m, r0, r1, 2 * plane,
            buf.data());
      counters->done.fetch_add(1);
    }
  };
  for (int64_t k = 1; k < threads && k < nblocks; ++k) {
    auto task = work;
    pool.Schedule(std::move(task));
  }
  work();
  while (counters->done.load() < nblocks) std::this_thread::yield();
  return ffi::Error::Success();
}

}  // namespace

#define JAXROD_BIND(C, R)                         \
  ffi::Ffi::Bind()                                \
      .Ctx<ffi::ThreadPool>()                     \
      .Arg<ffi::Buffer<ffi::C>>() /* g */         \
      .Arg<ffi::Buffer<ffi::R>>() /* d_0 */       \
      .Arg<ffi::Buffer<ffi::R>>() /* d_1 */       \
      .Arg<ffi::Buffer<ffi::R>>() /* d_2 */       \
      .Arg<ffi::Buffer<ffi::R>>() /* q = 1/|d|² */ \
      .Arg<ffi::Buffer<ffi::R>>() /* t */         \
      .Arg<ffi::Buffer<ffi::R>>() /* c */         \
      .Ret<ffi::Buffer<ffi::C>>()

XLA_FFI_DEFINE_HANDLER_SYMBOL(JaxrodProjectF64, (Project<ffi::C128, ffi::F64>), JAXROD_BIND(C128, F64));
XLA_FFI_DEFINE_HANDLER_SYMBOL(JaxrodProjectF32, (Project<ffi::C64, ffi::F32>), JAXROD_BIND(C64, F32));
