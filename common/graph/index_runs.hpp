// Gathers and scatters of dense blocks by an index map, as the map's runs:
// the stretches where consecutive positions go to consecutive indices. The
// planner moves a candidate's conditional (keys in its own order) into a
// combination's system (keys in the system's order) hundreds of times per
// decision; its ~150 indices fall in ~7 runs, so block copies replace
// element-by-element indexing. Every entry gets the same single operation
// as with Eigen's indexed views (M(rows, cols)): the results are identical.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace cobsp::graph {

class IndexRuns {
 public:
  struct Run {
    Eigen::Index from;    // first position
    Eigen::Index to;      // its index
    Eigen::Index length;  // positions from..from+length-1 -> to..to+length-1
  };
  IndexRuns() = default;
  // Position i -> indices[i] (each >= 0).
  explicit IndexRuns(const std::vector<int>& indices);
  // Positions 0..length-1 -> first..first+length-1.
  static IndexRuns stretch(Eigen::Index first, Eigen::Index length);
  Eigen::Index size() const { return size_; }
  // One past the largest index (0 when empty).
  Eigen::Index extent() const { return extent_; }
  const std::vector<Run>& runs() const { return runs_; }

 private:
  std::vector<Run> runs_;
  Eigen::Index size_ = 0;
  Eigen::Index extent_ = 0;
};

// out(rows[i], cols[j]) += in(i, j): `in` rows.size() x cols.size().
void add_at(const IndexRuns& rows, const IndexRuns& cols,
            const Eigen::Ref<const Eigen::MatrixXd>& in, Eigen::Ref<Eigen::MatrixXd> out);
// out(at[i], at[j]) += in(i, j) where at[i] >= at[j]: the lower triangle of
// a symmetric scatter (`in` square, at.size()), out's strict upper triangle
// untouched.
void add_lower_at(const IndexRuns& at, const Eigen::Ref<const Eigen::MatrixXd>& in,
                  Eigen::Ref<Eigen::MatrixXd> out);
// out(i, j) = in(rows[i], cols[j]): out rows.size() x cols.size().
Eigen::MatrixXd gather(const Eigen::Ref<const Eigen::MatrixXd>& in, const IndexRuns& rows,
                       const IndexRuns& cols);
// The same into a block of the caller's (rows.size() x cols.size()).
void gather(const Eigen::Ref<const Eigen::MatrixXd>& in, const IndexRuns& rows,
            const IndexRuns& cols, Eigen::Ref<Eigen::MatrixXd> out);

}  // namespace cobsp::graph
