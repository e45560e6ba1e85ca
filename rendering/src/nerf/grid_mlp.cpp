#include "vc3d/rendering/nerf/grid_mlp.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>

#include <omp.h>

#include <torch/autograd.h>

#include "simd_clones.h"
#include "vc3d/rendering/nerf/harmonic_embedding.h"

// The v8 helpers are always inlined into their callers, so the baseline clone's note that AVX
// vectors change the calling convention does not apply.
#pragma GCC diagnostic ignored "-Wpsabi"

namespace vc3d::rendering::nerf {
namespace {

constexpr int kBlock = 64;          // samples a block
constexpr float kMaxLogDensity = 15.0f;

int pad8(int n) { return (n + 7) / 8 * 8; }

// One linear layer, packed for the kernels: in K, out M; At = W^T (K x Mp) for the forward
// product, A = W (M x Kp) for the backward one, bias (Mp); zero padded.
struct Layer {
  int in = 0, out = 0, in_pad = 0, out_pad = 0;
  std::vector<float> At, A, bias;
};

Layer pack(const torch::Tensor& weight, const torch::Tensor& bias) {
  const torch::Tensor w = weight.detach().contiguous();
  const torch::Tensor b = bias.detach().contiguous();
  Layer l;
  l.out = static_cast<int>(w.size(0));
  l.in = static_cast<int>(w.size(1));
  l.in_pad = pad8(l.in);
  l.out_pad = pad8(l.out);
  l.At.assign(static_cast<std::size_t>(l.in) * l.out_pad, 0.0f);
  l.A.assign(static_cast<std::size_t>(l.out) * l.in_pad, 0.0f);
  l.bias.assign(l.out_pad, 0.0f);
  const float* pw = w.data_ptr<float>();
  for (int m = 0; m < l.out; ++m) {
    for (int k = 0; k < l.in; ++k) {
      l.At[static_cast<std::size_t>(k) * l.out_pad + m] = pw[m * l.in + k];
      l.A[static_cast<std::size_t>(m) * l.in_pad + k] = pw[m * l.in + k];
    }
    l.bias[m] = b.data_ptr<float>()[m];
  }
  return l;
}

// Eight floats as one GCC vector: an AVX register in the x86-64-v3 clone, two SSE registers in
// the baseline one. Loads and stores through memcpy are unaligned.
typedef float v8 __attribute__((vector_size(32)));
[[gnu::always_inline]] inline v8 load8(const float* p) {
  v8 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
[[gnu::always_inline]] inline void store8(float* p, v8 v) { std::memcpy(p, &v, sizeof v); }

// The products below keep a chunk of V vectors (8 V outputs) in registers and split the
// reduction into S = 8 / V interleaved partial sums: 8 independent FMA chains, which hide the
// FMA latency (4 to 5 cycles at two FMAs a cycle). Chunks of 4, 2 and 1 vectors cover any width
// that is a multiple of 8.

// out[0:8V] = start[0:8V] (0 where start is null) + sum_{t < T} a[t sa] r[t sr + 0:8V] (out may
// be start): a row of x B (t over x's columns) and a chunk of a weight gradient x^T dy (t over
// the block's samples).
template <int V>
[[gnu::always_inline]] inline void chunk_sum(const float* a, int sa, const float* r, int sr, int T,
                                             const float* start, float* out) {
  constexpr int S = 8 / V;
  v8 acc[S][V];
#pragma GCC unroll 8
  for (int s = 0; s < S; ++s)
#pragma GCC unroll 4
    for (int v = 0; v < V; ++v) acc[s][v] = v8{};
  int t = 0;
  for (; t + S <= T; t += S) {
#pragma GCC unroll 8
    for (int s = 0; s < S; ++s) {
      const float* row = r + static_cast<std::size_t>(t + s) * sr;
      const v8 w = v8{} + a[static_cast<std::size_t>(t + s) * sa];
#pragma GCC unroll 4
      for (int v = 0; v < V; ++v) acc[s][v] += w * load8(row + 8 * v);
    }
  }
  for (; t < T; ++t) {
    const float* row = r + static_cast<std::size_t>(t) * sr;
    const v8 w = v8{} + a[static_cast<std::size_t>(t) * sa];
#pragma GCC unroll 4
    for (int v = 0; v < V; ++v) acc[0][v] += w * load8(row + 8 * v);
  }
#pragma GCC unroll 4
  for (int v = 0; v < V; ++v) {
    v8 sum = start ? load8(start + 8 * v) : v8{};
#pragma GCC unroll 8
    for (int s = 0; s < S; ++s) sum += acc[s][v];
    store8(out + 8 * v, sum);
  }
}

// y[i][0:Mp] = bias + sum_{k < K} x[i][k] B[k][0:Mp] for i < rows; B is K x Mp.
[[gnu::always_inline]] inline void gemm_nn(const float* x, int ldx, int rows, int K,
                                           const float* B, int Mp, const float* bias, float* y,
                                           int ldy) {
  for (int i = 0; i < rows; ++i) {
    const float* xi = x + i * ldx;
    float* yi = y + i * ldy;
    int m = 0;
    for (; m + 32 <= Mp; m += 32) chunk_sum<4>(xi, 1, B + m, Mp, K, bias ? bias + m : nullptr, yi + m);
    for (; m + 16 <= Mp; m += 16) chunk_sum<2>(xi, 1, B + m, Mp, K, bias ? bias + m : nullptr, yi + m);
    for (; m < Mp; m += 8) chunk_sum<1>(xi, 1, B + m, Mp, K, bias ? bias + m : nullptr, yi + m);
  }
}

// G[k][0:Mp] += sum_{i < rows} x[i][k] dy[i][0:Mp] for k < K (a weight's gradient, transposed).
[[gnu::always_inline]] inline void gemm_tn_acc(const float* x, int ldx, int rows, int K,
                                               const float* dy, int ldd, int Mp, float* G) {
  for (int k = 0; k < K; ++k) {
    int m = 0;
    float* g = G + k * Mp;
    for (; m + 32 <= Mp; m += 32) chunk_sum<4>(x + k, ldx, dy + m, ldd, rows, g + m, g + m);
    for (; m + 16 <= Mp; m += 16) chunk_sum<2>(x + k, ldx, dy + m, ldd, rows, g + m, g + m);
    for (; m < Mp; m += 8) chunk_sum<1>(x + k, ldx, dy + m, ldd, rows, g + m, g + m);
  }
}

// Spherical harmonics of a unit direction, degree 1..4 (degree^2 values), as
// spherical_harmonics() (harmonic_embedding.h) defines them.
[[gnu::always_inline]] inline void sh_values(const float* d, int degree, float* out) {
  const float x = d[0], y = d[1], z = d[2];
  out[0] = 0.28209479177387814f;
  if (degree <= 1) return;
  out[1] = -0.48860251190291987f * y;
  out[2] = 0.48860251190291987f * z;
  out[3] = -0.48860251190291987f * x;
  if (degree <= 2) return;
  const float xx = x * x, yy = y * y, zz = z * z;
  out[4] = 1.0925484305920792f * x * y;
  out[5] = -1.0925484305920792f * y * z;
  out[6] = 0.31539156525252005f * (3 * zz - 1);
  out[7] = -1.0925484305920792f * x * z;
  out[8] = 0.5462742152960396f * (xx - yy);
  if (degree <= 3) return;
  out[9] = -0.5900435899266435f * y * (3 * xx - yy);
  out[10] = 2.890611442640554f * x * y * z;
  out[11] = -0.4570457994644658f * y * (5 * zz - 1);
  out[12] = 0.3731763325901154f * z * (5 * zz - 3);
  out[13] = -0.4570457994644658f * x * (5 * zz - 1);
  out[14] = 1.445305721320277f * z * (xx - yy);
  out[15] = -0.5900435899266435f * x * (xx - 3 * yy);
}

// The packed network and the activations of one block.
struct Network {
  std::vector<Layer> layers;  // density 0, 1; colour 2 .. (last: 3 outputs)
  int encoding = 0, geo = 0, sh_degree = 1;
};

struct Activations {
  // acts[0] = encoding (block x in_pad of layer 0); acts[j + 1] = output of layer j, except
  // that the colour input (after layer 1) is stored as acts[2] of width layer 2's in_pad.
  std::vector<std::vector<float>> acts;
  explicit Activations(const Network& net) {
    const int n = static_cast<int>(net.layers.size());
    acts.resize(n + 2);
    acts[0].assign(kBlock * net.layers[0].in_pad, 0.0f);
    for (int j = 0; j < n; ++j) acts[j + 1].assign(kBlock * net.layers[j].out_pad, 0.0f);
    acts[n + 1].assign(kBlock * net.layers[2].in_pad, 0.0f);  // colour input x
  }
};

// Forward of one block of `rows` samples; fills every activation. x (the colour input) lives in
// acts.back(); layer 2 reads it.
[[gnu::always_inline]] inline void block_forward(const Network& net, Activations& a, int rows,
                                                 const float* encoded, const float* directions,
                                                 const float* inside, float* density,
                                                 float* color) {
  const int n = static_cast<int>(net.layers.size());
  const Layer& l0 = net.layers[0];
  float* e = a.acts[0].data();
  for (int i = 0; i < rows; ++i)
    for (int k = 0; k < l0.in; ++k) e[i * l0.in_pad + k] = encoded[i * l0.in + k];
  // Density MLP.
  float* h1 = a.acts[1].data();
  gemm_nn(e, l0.in_pad, rows, l0.in, l0.At.data(), l0.out_pad, l0.bias.data(), h1, l0.out_pad);
  for (int j = 0; j < rows * l0.out_pad; ++j) h1[j] = std::max(h1[j], 0.0f);
  const Layer& l1 = net.layers[1];
  float* h = a.acts[2].data();
  gemm_nn(h1, l0.out_pad, rows, l1.in, l1.At.data(), l1.out_pad, l1.bias.data(), h, l1.out_pad);
  // Colour input: geometry features then SH of the direction.
  const Layer& c0 = net.layers[2];
  float* x = a.acts[n + 1].data();
  for (int i = 0; i < rows; ++i) {
    const float h0 = h[i * l1.out_pad];
    if (density) density[i] = inside[i] != 0.0f ? std::exp(std::min(h0, kMaxLogDensity)) : 0.0f;
    float* xi = x + i * c0.in_pad;
    for (int g = 0; g < net.geo; ++g) xi[g] = h[i * l1.out_pad + 1 + g];
    sh_values(directions + 3 * i, net.sh_degree, xi + net.geo);
  }
  // Colour MLP.
  const float* input = x;
  int ld = c0.in_pad;
  for (int j = 2; j < n; ++j) {
    const Layer& l = net.layers[j];
    float* y = a.acts[j + 1].data();
    gemm_nn(input, ld, rows, l.in, l.At.data(), l.out_pad, l.bias.data(), y, l.out_pad);
    if (j + 1 < n) {
      for (int q = 0; q < rows * l.out_pad; ++q) y[q] = std::max(y[q], 0.0f);
    } else {
      for (int i = 0; i < rows; ++i)
        for (int c = 0; c < 3; ++c) {
          float& v = y[i * l.out_pad + c];
          v = 1.0f / (1.0f + std::exp(-v));  // the sigmoid, kept for the backward pass
          if (color) color[3 * i + c] = v;
        }
    }
    input = y;
    ld = l.out_pad;
  }
}

VC3D_SIMD_CLONES void forward_all(const Network& net, std::int64_t n, const float* encoded,
                                  const float* directions, const float* inside, float* density,
                                  float* color) {
  const std::int64_t blocks = (n + kBlock - 1) / kBlock;
#pragma omp parallel
  {
    Activations a(net);
#pragma omp for schedule(static)
    for (std::int64_t b = 0; b < blocks; ++b) {
      const std::int64_t i0 = b * kBlock;
      const int rows = static_cast<int>(std::min<std::int64_t>(kBlock, n - i0));
      block_forward(net, a, rows, encoded + i0 * net.encoding, directions + 3 * i0, inside + i0,
                    density + i0, color + 3 * i0);
    }
  }
}

// Gradients of the layers (W^T as K x Mp and the bias), one set a thread.
struct Gradients {
  std::vector<std::vector<float>> weight_t, bias;
  explicit Gradients(const Network& net) {
    for (const Layer& l : net.layers) {
      weight_t.emplace_back(static_cast<std::size_t>(l.in) * l.out_pad, 0.0f);
      bias.emplace_back(l.out_pad, 0.0f);
    }
  }
};

// dy of one layer (rows x out_pad) -> its weight and bias gradients, and dx = dy W (rows x
// in_pad) into `dx` when given.
[[gnu::always_inline]] inline void layer_backward(const Layer& l, const float* x, int ldx,
                                                  const float* dy, int rows, float* gw,
                                                  float* gb, float* dx) {
  gemm_tn_acc(x, ldx, rows, l.in, dy, l.out_pad, l.out_pad, gw);
  for (int i = 0; i < rows; ++i)
    for (int m = 0; m < l.out_pad; ++m) gb[m] += dy[i * l.out_pad + m];
  if (dx) gemm_nn(dy, l.out_pad, rows, l.out, l.A.data(), l.in_pad, nullptr, dx, l.in_pad);
}

VC3D_SIMD_CLONES void backward_all(const Network& net, std::int64_t n, const float* encoded,
                                   const float* directions, const float* inside,
                                   const float* grad_density, const float* grad_color,
                                   float* grad_encoded, Gradients& total) {
  const int L = static_cast<int>(net.layers.size());
  const std::int64_t blocks = (n + kBlock - 1) / kBlock;
  std::vector<Gradients> partial(omp_get_max_threads(), Gradients(net));
#pragma omp parallel
  {
    Activations a(net);
    Gradients& g = partial[omp_get_thread_num()];
    // Two gradient buffers of the widest layer, used in turn down the layers.
    int widest = 0;
    for (const Layer& l : net.layers) widest = std::max({widest, l.in_pad, l.out_pad});
    std::vector<float> buf0(kBlock * widest), buf1(kBlock * widest);
#pragma omp for schedule(static)
    for (std::int64_t b = 0; b < blocks; ++b) {
      const std::int64_t i0 = b * kBlock;
      const int rows = static_cast<int>(std::min<std::int64_t>(kBlock, n - i0));
      block_forward(net, a, rows, encoded + i0 * net.encoding, directions + 3 * i0, inside + i0,
                    nullptr, nullptr);
      // Colour MLP, from the sigmoid down to the colour input x.
      float* dy = buf0.data();
      float* dx = buf1.data();
      {
        const Layer& out = net.layers[L - 1];
        const float* s = a.acts[L].data();
        for (int i = 0; i < rows; ++i)
          for (int m = 0; m < out.out_pad; ++m) {
            const float v = s[i * out.out_pad + m];
            dy[i * out.out_pad + m] =
                m < 3 ? grad_color[3 * (i0 + i) + m] * v * (1.0f - v) : 0.0f;
          }
      }
      for (int j = L - 1; j >= 2; --j) {
        const Layer& l = net.layers[j];
        const float* x = j == 2 ? a.acts[L + 1].data() : a.acts[j].data();
        const int ldx = j == 2 ? l.in_pad : net.layers[j - 1].out_pad;
        layer_backward(l, x, ldx, dy, rows, g.weight_t[j].data(), g.bias[j].data(), dx);
        if (j > 2) {  // through the ReLU of the layer below
          for (int q = 0; q < rows * l.in_pad; ++q) dx[q] = x[q] > 0.0f ? dx[q] : 0.0f;
        }
        std::swap(dy, dx);
      }
      // dy now holds d(colour input) (rows x in_pad of layer 2): its first G values are
      // d h_1..G; d h_0 comes from the density.
      const Layer& l1 = net.layers[1];
      const Layer& c0 = net.layers[2];
      const float* h = a.acts[2].data();
      for (int i = 0; i < rows; ++i) {
        float* dh = dx + i * l1.out_pad;
        const float h0 = h[i * l1.out_pad];
        const bool live = inside[i0 + i] != 0.0f && h0 <= kMaxLogDensity;
        dh[0] = live ? grad_density[i0 + i] * std::exp(h0) : 0.0f;
        for (int q = 0; q < net.geo; ++q) dh[1 + q] = dy[i * c0.in_pad + q];
        for (int q = 1 + net.geo; q < l1.out_pad; ++q) dh[q] = 0.0f;
      }
      std::swap(dy, dx);  // dy = d h (rows x l1.out_pad)
      const Layer& l0 = net.layers[0];
      const float* h1 = a.acts[1].data();
      layer_backward(l1, h1, l0.out_pad, dy, rows, g.weight_t[1].data(), g.bias[1].data(), dx);
      for (int q = 0; q < rows * l0.out_pad; ++q) dx[q] = h1[q] > 0.0f ? dx[q] : 0.0f;
      std::swap(dy, dx);  // dy = d(pre-ReLU h1)
      layer_backward(l0, a.acts[0].data(), l0.in_pad, dy, rows, g.weight_t[0].data(),
                     g.bias[0].data(), grad_encoded ? dx : nullptr);
      if (grad_encoded) {
        for (int i = 0; i < rows; ++i)
          for (int k = 0; k < l0.in; ++k)
            grad_encoded[(i0 + i) * l0.in + k] = dx[i * l0.in_pad + k];
      }
    }
  }
  for (const Gradients& g : partial)
    for (std::size_t j = 0; j < g.weight_t.size(); ++j) {
      for (std::size_t q = 0; q < g.weight_t[j].size(); ++q) total.weight_t[j][q] += g.weight_t[j][q];
      for (std::size_t q = 0; q < g.bias[j].size(); ++q) total.bias[j][q] += g.bias[j][q];
    }
}

VC3D_SIMD_CLONES void density_all(const Layer& l0, const float* w1_row0, float b1_0,
                                  std::int64_t n, const float* encoded, const float* inside,
                                  float* density) {
  const std::int64_t blocks = (n + kBlock - 1) / kBlock;
#pragma omp parallel
  {
    std::vector<float> e(kBlock * l0.in_pad, 0.0f), h1(kBlock * l0.out_pad);
#pragma omp for schedule(static)
    for (std::int64_t b = 0; b < blocks; ++b) {
      const std::int64_t i0 = b * kBlock;
      const int rows = static_cast<int>(std::min<std::int64_t>(kBlock, n - i0));
      for (int i = 0; i < rows; ++i)
        for (int k = 0; k < l0.in; ++k) e[i * l0.in_pad + k] = encoded[(i0 + i) * l0.in + k];
      gemm_nn(e.data(), l0.in_pad, rows, l0.in, l0.At.data(), l0.out_pad, l0.bias.data(),
              h1.data(), l0.out_pad);
      for (int i = 0; i < rows; ++i) {
        float h0 = b1_0;
        const float* hi = h1.data() + i * l0.out_pad;
        for (int m = 0; m < l0.out; ++m) h0 += w1_row0[m] * std::max(hi[m], 0.0f);
        density[i0 + i] =
            inside[i0 + i] != 0.0f ? std::exp(std::min(h0, kMaxLogDensity)) : 0.0f;
      }
    }
  }
}

void check_parameters(const torch::Tensor& encoded, const GridMlpParameters& p, bool with_color,
                      int sh_degree) {
  TORCH_CHECK(p.density.size() == 4, "grid MLP: density parameters must be {W0, b0, W1, b1}, got ",
              p.density.size(), " tensors");
  TORCH_CHECK(!with_color || (p.color.size() >= 4 && p.color.size() % 2 == 0),
              "grid MLP: colour parameters must be {W, b} pairs, at least two layers, got ",
              p.color.size(), " tensors");
  TORCH_CHECK(encoded.dim() == 2, "grid MLP: encoded must be (N, E), got ", encoded.sizes());
  std::vector<torch::Tensor> all = p.density;
  if (with_color) all.insert(all.end(), p.color.begin(), p.color.end());
  std::int64_t in = encoded.size(1);
  for (std::size_t j = 0; j < all.size(); j += 2) {
    const torch::Tensor& w = all[j];
    const torch::Tensor& b = all[j + 1];
    TORCH_CHECK(w.dim() == 2 && b.dim() == 1 && b.size(0) == w.size(0),
                "grid MLP: layer ", j / 2, " must be weight (out, in) and bias (out), got ",
                w.sizes(), " and ", b.sizes());
    if (j == 4) {  // the first colour layer reads G geometry features and the SH values
      const std::int64_t geo = p.density[2].size(0) - 1;
      in = geo + static_cast<std::int64_t>(sh_degree) * sh_degree;
    }
    TORCH_CHECK(w.size(1) == in, "grid MLP: layer ", j / 2, " takes ", w.size(1),
                " inputs, expected ", in);
    TORCH_CHECK(w.scalar_type() == torch::kFloat && b.scalar_type() == torch::kFloat &&
                    w.device().is_cpu() && b.device().is_cpu(),
                "grid MLP: the fused kernel needs float32 CPU parameters");
    in = w.size(0);
  }
  TORCH_CHECK(!with_color || in == 3, "grid MLP: the colour MLP must end in 3 outputs, got ", in);
  TORCH_CHECK(encoded.scalar_type() == torch::kFloat && encoded.device().is_cpu(),
              "grid MLP: the fused kernel needs a float32 CPU encoding, got ",
              encoded.scalar_type(), " on ", encoded.device());
}

Network pack_network(const torch::Tensor& encoded, const std::vector<torch::Tensor>& params,
                     int sh_degree) {
  Network net;
  for (std::size_t j = 0; j < params.size(); j += 2) net.layers.push_back(pack(params[j], params[j + 1]));
  net.encoding = static_cast<int>(encoded.size(1));
  net.geo = net.layers[1].out - 1;
  net.sh_degree = sh_degree;
  return net;
}

class GridMlpFunction : public torch::autograd::Function<GridMlpFunction> {
 public:
  // params: density then colour parameters, weight and bias of each layer in turn.
  static torch::autograd::variable_list forward(torch::autograd::AutogradContext* ctx,
                                                torch::Tensor encoded, torch::Tensor directions,
                                                torch::Tensor inside, at::TensorList params,
                                                int64_t sh_degree) {
    encoded = encoded.contiguous();
    directions = directions.to(torch::kFloat).contiguous();
    inside = inside.to(torch::kFloat).contiguous();
    const std::vector<torch::Tensor> p(params.begin(), params.end());
    const Network net = pack_network(encoded, p, static_cast<int>(sh_degree));
    const std::int64_t n = encoded.size(0);
    auto density = torch::empty({n}, encoded.options());
    auto color = torch::empty({n, 3}, encoded.options());
    forward_all(net, n, encoded.data_ptr<float>(), directions.data_ptr<float>(),
                inside.data_ptr<float>(), density.data_ptr<float>(), color.data_ptr<float>());
    std::vector<torch::Tensor> saved = {encoded, directions, inside};
    saved.insert(saved.end(), p.begin(), p.end());
    ctx->save_for_backward(saved);
    ctx->saved_data["sh_degree"] = sh_degree;
    return {density, color};
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const torch::Tensor& encoded = saved[0];
    const torch::Tensor& directions = saved[1];
    const torch::Tensor& inside = saved[2];
    const std::vector<torch::Tensor> p(saved.begin() + 3, saved.end());
    const Network net = pack_network(encoded, p, static_cast<int>(ctx->saved_data["sh_degree"].toInt()));
    const std::int64_t n = encoded.size(0);
    const torch::Tensor gd = grads[0].defined() ? grads[0].to(torch::kFloat).contiguous()
                                                : torch::zeros({n}, encoded.options());
    const torch::Tensor gc = grads[1].defined() ? grads[1].to(torch::kFloat).contiguous()
                                                : torch::zeros({n, 3}, encoded.options());
    const bool want_encoded = ctx->needs_input_grad(0);
    torch::Tensor grad_encoded = want_encoded ? torch::empty_like(encoded) : torch::Tensor();
    Gradients total(net);
    backward_all(net, n, encoded.data_ptr<float>(), directions.data_ptr<float>(),
                 inside.data_ptr<float>(), gd.data_ptr<float>(), gc.data_ptr<float>(),
                 want_encoded ? grad_encoded.data_ptr<float>() : nullptr, total);
    torch::autograd::variable_list out = {grad_encoded, torch::Tensor(), torch::Tensor()};
    for (std::size_t j = 0; j < net.layers.size(); ++j) {
      const Layer& l = net.layers[j];
      auto gw = torch::empty({l.out, l.in}, encoded.options());
      auto gb = torch::empty({l.out}, encoded.options());
      float* pw = gw.data_ptr<float>();
      for (int m = 0; m < l.out; ++m) {
        for (int k = 0; k < l.in; ++k)
          pw[m * l.in + k] = total.weight_t[j][static_cast<std::size_t>(k) * l.out_pad + m];
        gb.data_ptr<float>()[m] = total.bias[j][m];
      }
      out.push_back(gw);
      out.push_back(gb);
    }
    out.push_back(torch::Tensor());  // sh_degree
    return out;
  }
};

}  // namespace

std::string to_string(FieldKernel kernel) { return kernel == FieldKernel::fused ? "fused" : "ops"; }

FieldKernel parse_field_kernel(const std::string& name) {
  if (name == "fused") return FieldKernel::fused;
  if (name == "ops") return FieldKernel::ops;
  throw std::invalid_argument("field kernel '" + name + "' is unknown; expected fused or ops");
}

FieldOutput grid_mlps_fused(const torch::Tensor& encoded, const torch::Tensor& directions,
                            const torch::Tensor& inside, const GridMlpParameters& parameters,
                            int sh_degree) {
  TORCH_CHECK(sh_degree >= 1 && sh_degree <= 4, "grid MLP: sh_degree must be 1..4, got ", sh_degree);
  check_parameters(encoded, parameters, true, sh_degree);
  const std::int64_t n = encoded.size(0);
  TORCH_CHECK(directions.dim() == 2 && directions.size(0) == n && directions.size(1) == 3,
              "grid MLP: directions must be (", n, ", 3), got ", directions.sizes());
  TORCH_CHECK(inside.dim() == 1 && inside.size(0) == n, "grid MLP: inside must be (", n,
              "), got ", inside.sizes());
  std::vector<torch::Tensor> params = parameters.density;
  params.insert(params.end(), parameters.color.begin(), parameters.color.end());
  const auto out = GridMlpFunction::apply(encoded, directions.detach(), inside.detach(),
                                          at::TensorList(params), sh_degree);
  return {out[0], out[1]};
}

torch::Tensor grid_density_fused(const torch::Tensor& encoded, const torch::Tensor& inside,
                                 const GridMlpParameters& parameters) {
  check_parameters(encoded, parameters, false, 1);
  const std::int64_t n = encoded.size(0);
  TORCH_CHECK(inside.dim() == 1 && inside.size(0) == n, "grid MLP: inside must be (", n,
              "), got ", inside.sizes());
  bool differentiable = encoded.requires_grad();
  for (const auto& t : parameters.density) differentiable = differentiable || t.requires_grad();
  TORCH_CHECK(!(torch::GradMode::is_enabled() && differentiable),
              "grid_density_fused: not differentiable; call it under torch::NoGradGuard or use "
              "grid_density_ops");
  const torch::Tensor e = encoded.contiguous();
  const torch::Tensor in = inside.to(torch::kFloat).contiguous();
  const Layer l0 = pack(parameters.density[0], parameters.density[1]);
  const torch::Tensor w1 = parameters.density[2].detach().contiguous();
  auto density = torch::empty({n}, encoded.options());
  density_all(l0, w1.data_ptr<float>(), parameters.density[3].detach()[0].item<float>(), n,
              e.data_ptr<float>(), in.data_ptr<float>(), density.data_ptr<float>());
  return density;
}

namespace {
torch::Tensor linear(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b) {
  return torch::addmm(b, x, w.t());
}
torch::Tensor density_of(const torch::Tensor& h, const torch::Tensor& inside) {
  return torch::exp(h.select(1, 0).clamp_max(kMaxLogDensity)) * inside.to(h.scalar_type());
}
}  // namespace

FieldOutput grid_mlps_ops(const torch::Tensor& encoded, const torch::Tensor& directions,
                          const torch::Tensor& inside, const GridMlpParameters& p,
                          int sh_degree) {
  const auto& d = p.density;
  const auto h = linear(torch::relu(linear(encoded, d[0], d[1])), d[2], d[3]);
  FieldOutput out;
  out.density = density_of(h, inside);
  const auto sh = spherical_harmonics(directions, sh_degree);
  auto x = torch::cat({h.narrow(1, 1, h.size(1) - 1), sh}, -1);
  const std::size_t layers = p.color.size() / 2;
  for (std::size_t j = 0; j < layers; ++j) {
    x = linear(x, p.color[2 * j], p.color[2 * j + 1]);
    x = j + 1 < layers ? torch::relu(x) : torch::sigmoid(x);
  }
  out.color = x;
  return out;
}

torch::Tensor grid_density_ops(const torch::Tensor& encoded, const torch::Tensor& inside,
                               const GridMlpParameters& p) {
  const auto& d = p.density;
  return density_of(linear(torch::relu(linear(encoded, d[0], d[1])), d[2], d[3]), inside);
}

}  // namespace vc3d::rendering::nerf
