#include "graph/index_runs.hpp"

#include <algorithm>

#include "core/status.hpp"

namespace cobsp::graph {

IndexRuns::IndexRuns(const std::vector<int>& indices)
    : size_(static_cast<Eigen::Index>(indices.size())) {
  for (Eigen::Index i = 0; i < size_; ++i) {
    const Eigen::Index to = indices[static_cast<std::size_t>(i)];
    COBSP_CHECK(to >= 0, "an index map's indices are >= 0");
    extent_ = std::max(extent_, to + 1);
    if (!runs_.empty() && runs_.back().to + runs_.back().length == to) {
      ++runs_.back().length;
    } else {
      runs_.push_back({i, to, 1});
    }
  }
}

IndexRuns IndexRuns::stretch(Eigen::Index first, Eigen::Index length) {
  COBSP_CHECK(first >= 0 && length >= 0, "a stretch of indices starts at >= 0");
  IndexRuns out;
  out.size_ = length;
  if (length > 0) {
    out.runs_.push_back({0, first, length});
    out.extent_ = first + length;
  }
  return out;
}

void add_at(const IndexRuns& rows, const IndexRuns& cols,
            const Eigen::Ref<const Eigen::MatrixXd>& in, Eigen::Ref<Eigen::MatrixXd> out) {
  COBSP_CHECK(in.rows() == rows.size() && in.cols() == cols.size() && rows.extent() <= out.rows() &&
                  cols.extent() <= out.cols(),
              "a scattered block matches its index maps and their target");
  for (const IndexRuns::Run& c : cols.runs()) {
    for (const IndexRuns::Run& r : rows.runs()) {
      out.block(r.to, c.to, r.length, c.length) += in.block(r.from, c.from, r.length, c.length);
    }
  }
}

void add_lower_at(const IndexRuns& at, const Eigen::Ref<const Eigen::MatrixXd>& in,
                  Eigen::Ref<Eigen::MatrixXd> out) {
  COBSP_CHECK(in.rows() == at.size() && in.cols() == at.size() && at.extent() <= out.rows() &&
                  at.extent() <= out.cols(),
              "a scattered block matches its index map and its target");
  for (const IndexRuns::Run& c : at.runs()) {
    for (const IndexRuns::Run& r : at.runs()) {
      if (r.to >= c.to + c.length - 1) {  // all on or below the diagonal
        out.block(r.to, c.to, r.length, c.length) += in.block(r.from, c.from, r.length, c.length);
      } else if (r.to + r.length > c.to) {  // across it: column by column
        for (Eigen::Index k = 0; k < c.length; ++k) {
          const Eigen::Index skip = std::max<Eigen::Index>(0, c.to + k - r.to);
          if (skip >= r.length) continue;
          out.col(c.to + k).segment(r.to + skip, r.length - skip) +=
              in.col(c.from + k).segment(r.from + skip, r.length - skip);
        }
      }
    }
  }
}

void gather(const Eigen::Ref<const Eigen::MatrixXd>& in, const IndexRuns& rows,
            const IndexRuns& cols, Eigen::Ref<Eigen::MatrixXd> out) {
  COBSP_CHECK(rows.extent() <= in.rows() && cols.extent() <= in.cols(),
              "a gather's index maps lie in its source");
  COBSP_CHECK(out.rows() == rows.size() && out.cols() == cols.size(),
              "a gather's output block matches its index maps");
  for (const IndexRuns::Run& c : cols.runs()) {
    for (const IndexRuns::Run& r : rows.runs()) {
      out.block(r.from, c.from, r.length, c.length) = in.block(r.to, c.to, r.length, c.length);
    }
  }
}

Eigen::MatrixXd gather(const Eigen::Ref<const Eigen::MatrixXd>& in, const IndexRuns& rows,
                       const IndexRuns& cols) {
  Eigen::MatrixXd out(rows.size(), cols.size());
  gather(in, rows, cols, out);
  return out;
}

}  // namespace cobsp::graph
