#pragma once
// Internal to vc3d's libraries (not installed): the one nanoflann kd-tree wrapper, shared by
// vc3d::geometry (double points, std::size_t indices) and vc3d::learning (float or double
// points, 32-bit indices). nanoflann is header-only and kept; this type keeps its types out of
// every public header.
#include <algorithm>
#include <cstddef>
#include <utility>
#include <vector>

#include <nanoflann.hpp>

namespace vc3d::detail {

/// A kd-tree over a contiguous (n, 3) row-major array of T (x0 y0 z0 x1 ...), kept by pointer:
/// the array must outlive the tree. Neither copyable nor movable (nanoflann keeps a reference
/// to the adaptor inside).
template <class T, class IndexT = std::size_t>
class PointKdTree {
 public:
  /// Builds the tree once; `leaf_size` is nanoflann's maximum leaf size.
  PointKdTree(const T* points, std::size_t n, std::size_t leaf_size = 10)
      : adaptor_{points, n}, index_(3, adaptor_, nanoflann::KDTreeSingleIndexAdaptorParams(leaf_size)) {}
  PointKdTree(const PointKdTree&) = delete;
  PointKdTree& operator=(const PointKdTree&) = delete;

  std::size_t size() const { return adaptor_.n; }

  /// Runs a nanoflann result set (addPoint/worstDist/full) for the query point q[0..2].
  template <class ResultSet>
  void find(ResultSet& result, const T* q, int checks = 32, bool sorted = true) const {
    index_.findNeighbors(result, q, nanoflann::SearchParams(checks, 0.0f, sorted));
  }

  /// Index of the nearest point and its squared distance.
  std::pair<IndexT, T> nearest(const T* q) const {
    IndexT idx = 0;
    T d2 = 0;
    nanoflann::KNNResultSet<T, IndexT> result(1);
    result.init(&idx, &d2);
    find(result, q);
    return {idx, d2};
  }

  /// The k nearest points (fewer when the tree is smaller), sorted by distance.
  void knn(const T* q, std::size_t k, std::vector<IndexT>& idx, std::vector<T>& d2) const {
    k = std::min(k, size());
    idx.resize(k);
    d2.resize(k);
    const std::size_t found = index_.knnSearch(q, k, idx.data(), d2.data());
    idx.resize(found);
    d2.resize(found);
  }

  /// Every point within `radius` (unsorted): (index, squared distance) pairs.
  void radius(const T* q, T radius, std::vector<std::pair<IndexT, T>>& matches) const {
    nanoflann::SearchParams params;
    params.sorted = false;
    index_.radiusSearch(q, radius * radius, matches, params);
  }

 private:
  struct Adaptor {
    const T* points;
    std::size_t n;
    std::size_t kdtree_get_point_count() const { return n; }
    T kdtree_get_pt(IndexT i, std::size_t dim) const { return points[3 * static_cast<std::size_t>(i) + dim]; }
    template <class BBox>
    bool kdtree_get_bbox(BBox&) const {
      return false;
    }
  };
  using Index = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<T, Adaptor, T, IndexT>, Adaptor, 3,
                                                    IndexT>;
  Adaptor adaptor_;
  Index index_;
};

}  // namespace vc3d::detail
