#pragma once
/// Background-activity filters: the paper's 9x9 kNN filter and the BAF and STCF baselines.
///
/// All three keep a surface of active events (the last timestamp of each pixel) and pass an event
/// when at least k distinct neighbouring pixels of its window (its own pixel excluded) fired within
/// dt before it:
///   - the paper's filter: a 9x9 window, k neighbours (Yasin et al.);
///   - BAF: a 3x3 window, k = 1 (Delbruck 2008, "any of the 8 neighbours");
///   - STCF: a 3x3 window, k of 8 (Guo and Delbruck 2022, spatio-temporal correlation filter).

#include <cstdint>
#include <string>
#include <vector>

#include "core/types.hpp"

namespace noctua {

class CorrelationFilter {
 public:
  /// The defaults are the best of the ROC harness (results/quality/filter_roc.md): the paper's 9x9
  /// window with k = 4 same-polarity neighbours within 5 ms.
  struct Params {
    int window = 9;         ///< Side of the square window in pixels (odd, 3..15).
    int k = 4;              ///< Distinct neighbours that must have fired within dt.
    int64_t dt_us = 5'000;  ///< Support window in microseconds.
    /// Count only neighbours that fired an event of the event's own polarity within dt (one
    /// surface of active events per polarity).
    bool polarity_aware = true;
    bool first_event_passes = false;  ///< The first event ever seen at a pixel passes unchecked.
    /// Throws noctua::Error naming the first invalid field.
    void Validate() const;
  };

  /// The paper's 9x9 kNN filter with k = 2 of any polarity (the paper gives no k or dt).
  static Params PaperParams(int64_t dt_us = 5'000) { return {9, 2, dt_us, false, false}; }
  /// BAF: any of the 8 neighbours within dt.
  static Params BafParams(int64_t dt_us = 10'000) { return {3, 1, dt_us, false, false}; }
  /// STCF: k of the 8 neighbours within dt.
  static Params StcfParams(int k = 2, int64_t dt_us = 10'000) {
    return {3, k, dt_us, false, false};
  }

  CorrelationFilter(Resolution resolution, const Params& params);

  /// Updates the surface with e and says whether e passes. Events must come in time order; an
  /// event off the sensor is rejected and changes nothing. Accept leaves the counters alone
  /// (Process and Classify count their events and time).
  bool Accept(const Event& e) noexcept;
  /// Appends the events of in that pass to out.
  void Process(EventSpan in, std::vector<Event>& out);
  /// Writes 1 for each event of in that passes and 0 otherwise (for ROC evaluation).
  void Classify(EventSpan in, std::vector<uint8_t>& keep);
  /// Forgets every past event.
  void Reset();

  [[nodiscard]] const Params& params() const { return params_; }
  [[nodiscard]] const StageCounters& counters() const { return counters_; }
  [[nodiscard]] Resolution resolution() const { return resolution_; }
  /// A short name for tables: "knn9 k=2", "baf", "stcf k=2".
  [[nodiscard]] std::string Name() const;

 private:
  static constexpr int32_t kNever = INT32_MIN / 2;

  /// Runs the filter over in, calling sink(i, passes) for each event; kRadius 0 reads the
  /// radius at run time, kFirstPasses is params_.first_event_passes. The surfaces, the time base
  /// and the parameters are held in locals for the whole span.
  template <int kRadius, bool kFirstPasses, typename Sink>
  void Scan(EventSpan in, Sink&& sink) noexcept;
  template <typename Sink>
  void Dispatch(EventSpan in, Sink&& sink) noexcept;
  void Rebase(int64_t new_base) noexcept;

  Resolution resolution_;
  Params params_;
  int radius_;
  int stride_;  ///< Row stride of the padded surfaces.
  int64_t base_us_ = 0;
  bool has_base_ = false;
  int32_t dt_;
  std::vector<int32_t> surface_[2];  ///< [0] OFF and ON together, or OFF only; [1] ON only.
  StageCounters counters_;
};

}  // namespace noctua
