// A log's JSON messages of numbers, assembled from one float64 buffer (cosim/core/json_batch.py
// prepares the program): the numbers gathered into one array for orjson to format at once, then the
// fixed text, each formatted number and each boolean copied into the messages.
#pragma once

#include "run.hpp" // vector_of

#include <string>
#include <string_view>

namespace cosim
{
  class JsonAssembly
  {
  public:
    /// buffer (N,) the outputs; take (k,) where each number comes from (>= 0: the buffer's entry, -1: t,
    /// below: the extra number -take - 2); lits the fixed text, lit_at its pieces' offsets; ops (m, 2)
    /// the assembly (0: a literal piece, 1: the next number, 2: the flag of group a, 3: a message's end);
    /// groups (g, w) the entries of each flag; n_extra the extra numbers.
    JsonAssembly(
      py::array buffer, py::array take, py::bytes lits, py::array lit_at, py::array ops, py::array groups,
      py::ssize_t n_extra)
      : lits_(lits)
    {
      py::ssize_t n, k, a, m2;
      buffer_ = vector_of<double>(buffer, "buffer", n, keep_, false);
      take_ = vector_of<py::ssize_t>(take, "take", k, keep_, false);
      lit_at_ = vector_of<py::ssize_t>(lit_at, "lit_at", a, keep_, false);
      ops_ = vector_of<py::ssize_t>(ops.attr("reshape")(-1), "ops", m2, keep_, false);
      if (groups.ndim() != 2)
        throw std::invalid_argument("JsonAssembly: groups must be (g, w)");
      width_ = groups.shape(1);
      py::ssize_t gw;
      groups_ = vector_of<py::ssize_t>(groups.attr("reshape")(-1), "groups", gw, keep_, false);
      for (py::ssize_t i = 0; i < k; ++i)
        if (take_[i] >= n || take_[i] < -1 - n_extra)
          throw std::out_of_range("JsonAssembly: a number from outside the buffer or the extra numbers");
      for (py::ssize_t i = 0; i < gw; ++i)
        if (groups_[i] < 0 || groups_[i] >= n)
          throw std::out_of_range("JsonAssembly: a flag from outside the buffer");
      n_ops_ = m2 / 2;
      for (py::ssize_t i = 0; i < n_ops_; ++i)
        messages_ += ops_[2 * i] == 3;
      values_ = py::array_t<double>(k);
      extra_.assign(n_extra, 0.0);
      capacity_ = (std::size_t)py::len(lits) + 32 * (std::size_t)k + 5 * (std::size_t)(gw / (width_ ? width_ : 1));
    }

    /// The numbers of this point into `values` (for orjson): t and the extra numbers among them.
    py::array_t<double> gather(double t, std::vector<double> extra)
    {
      if (extra.size() != extra_.size())
        throw std::invalid_argument(
          "gather: " + std::to_string(extra_.size()) + " extra numbers expected, got " + std::to_string(extra.size()));
      std::copy(extra.begin(), extra.end(), extra_.begin());
      double * v = values_.mutable_data();
      for (py::ssize_t i = 0; i < values_.shape(0); ++i)
      {
        const py::ssize_t j = take_[i];
        v[i] = j >= 0 ? buffer_[j] : j == -1 ? t : extra_[-j - 2];
      }
      return values_;
    }

    /// The messages from orjson's text of `values` ([x,y,...]): each the bytes of its JSON object.
    py::list assemble(py::bytes text)
    {
      const std::string_view lits(lits_), numbers(text);
      std::string out;
      out.reserve(capacity_);
      py::list messages;
      std::size_t p = 1, start = 0; // in the text (after its '['), where the message began in out
      for (py::ssize_t i = 0; i < n_ops_; ++i)
      {
        const py::ssize_t op = ops_[2 * i], a = ops_[2 * i + 1];
        if (op == 0)
          out.append(lits.substr(lit_at_[a], lit_at_[a + 1] - lit_at_[a]));
        else if (op == 1)
        {
          const std::size_t q = numbers.find_first_of(",]", p); // up to its ',' or the closing ']'
          out.append(numbers.substr(p, q - p));
          p = q + 1;
        }
        else if (op == 2) // true where no entry is NaN and one is above 0.5: x.max() > 0.5
        {
          bool nan = false, above = false;
          for (py::ssize_t e = 0; e < width_; ++e)
          {
            const double x = buffer_[groups_[a * width_ + e]];
            if (x != x)
              nan = true;
            else if (x > 0.5)
              above = true;
          }
          out.append(above && !nan ? "true" : "false");
        }
        else
        {
          messages.append(py::bytes(out.data() + start, out.size() - start));
          start = out.size();
        }
      }
      return messages;
    }

  private:
    std::string lits_;
    std::vector<py::object> keep_;
    const double * buffer_;
    const py::ssize_t *take_, *lit_at_, *ops_, *groups_;
    py::ssize_t width_ = 1, n_ops_ = 0, messages_ = 0;
    py::array_t<double> values_;
    std::vector<double> extra_;
    std::size_t capacity_ = 0;
  };
} // namespace cosim
