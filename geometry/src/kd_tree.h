#pragma once
// Internal: a 3D kd-tree over a Points matrix (nanoflann, header-only, kept library), hidden
// behind this small type so no nanoflann type reaches a public header.
#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include <nanoflann.hpp>

#include "vc3d/geometry/types.h"

namespace vc3d::geometry::detail {

class KdTree {
 public:
  /// Indexes `points` (kept by reference: it must outlive the tree).
  explicit KdTree(const Points& points) : adaptor_{&points}, index_(3, adaptor_, {10}) {
    index_.buildIndex();
  }
  Eigen::Index size() const { return adaptor_.points->rows(); }

  /// Index of the nearest point and its squared distance.
  std::pair<Eigen::Index, double> nearest(const double* q) const {
    std::size_t idx = 0;
    double d2 = 0;
    nanoflann::KNNResultSet<double, std::size_t> result(1);
    result.init(&idx, &d2);
    index_.findNeighbors(result, q, nanoflann::SearchParams(10));
    return {static_cast<Eigen::Index>(idx), d2};
  }

  /// Runs a nanoflann result set (internal use).
  template <class ResultSet>
  void find(ResultSet& result, const double* q) const {
    index_.findNeighbors(result, q, nanoflann::SearchParams(10));
  }

  /// The k nearest points (fewer when the tree is smaller), sorted by distance.
  void knn(const double* q, std::size_t k, std::vector<std::size_t>& idx,
           std::vector<double>& d2) const {
    k = std::min<std::size_t>(k, static_cast<std::size_t>(size()));
    idx.resize(k);
    d2.resize(k);
    const std::size_t found = index_.knnSearch(q, k, idx.data(), d2.data());
    idx.resize(found);
    d2.resize(found);
  }

  /// Every point within `radius` (unsorted): (index, squared distance) pairs.
  void radius(const double* q, double radius,
              std::vector<std::pair<std::size_t, double>>& matches) const {
    nanoflann::SearchParams params;
    params.sorted = false;
    index_.radiusSearch(q, radius * radius, matches, params);
  }

 private:
  struct Adaptor {
    const Points* points;
    std::size_t kdtree_get_point_count() const { return static_cast<std::size_t>(points->rows()); }
    double kdtree_get_pt(std::size_t i, std::size_t dim) const {
      return (*points)(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(dim));
    }
    template <class BBox>
    bool kdtree_get_bbox(BBox&) const {
      return false;
    }
  };
  using Index = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Adaptor>,
                                                    Adaptor, 3, std::size_t>;
  Adaptor adaptor_;
  Index index_;
};

}  // namespace vc3d::geometry::detail
