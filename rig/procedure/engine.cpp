#include "rig/procedure/engine.hpp"

#include <cmath>
#include <limits>

#include "drivers/ins/calibration_blocks.hpp"
#include "rig/base/number_text.hpp"
#include "rig/procedure/calculator.hpp"
#include "rig/procedure/upload.hpp"

namespace rig::procedure {

std::string_view to_string(Outcome outcome) {
  switch (outcome) {
    case Outcome::pass:
      return "pass";
    case Outcome::fail:
      return "fail";
    case Outcome::aborted:
      return "aborted";
    case Outcome::error:
      return "error";
  }
  return "?";
}

std::string_view to_string(StepOutcome outcome) {
  switch (outcome) {
    case StepOutcome::pass:
      return "pass";
    case StepOutcome::fail:
      return "fail";
    case StepOutcome::error:
      return "error";
    case StepOutcome::skipped:
      return "skipped";
    case StepOutcome::aborted:
      return "aborted";
  }
  return "?";
}

Measurement Measurement::at_most(std::string name, double value, double high, std::string unit) {
  Measurement m{std::move(name), value, std::move(unit), std::nullopt, high, nullptr, true};
  m.pass = std::isfinite(value) && value <= high;
  return m;
}

Measurement Measurement::count_at_least(std::string name, std::size_t value, std::size_t low) {
  Measurement m{std::move(name), value, "", double(low), std::nullopt, nullptr, true};
  m.pass = value >= low;
  return m;
}

Measurement Measurement::within(std::string name, double value, double low, double high,
                                std::string unit) {
  Measurement m{std::move(name), value, std::move(unit), low, high, nullptr, true};
  m.pass = std::isfinite(value) && value >= low && value <= high;
  return m;
}

Measurement Measurement::equals(std::string name, nlohmann::json value, nlohmann::json expected,
                                std::string unit) {
  Measurement m{std::move(name), value, std::move(unit), std::nullopt, std::nullopt,
                expected,        true};
  m.pass = value == expected;
  return m;
}

const CaptureResult* RunRecord::capture(const std::string& name) const {
  for (const auto& c : captures)
    if (c.name == name) return &c;
  return nullptr;
}

const ResultRecord* RunRecord::result(const std::string& name) const {
  for (const auto& r : results)
    if (r.name == name) return &r;
  return nullptr;
}

const ImuEstimateRecord* RunRecord::imu_estimate(const std::string& name) const {
  for (const auto& r : imu_estimates)
    if (r.name == name) return &r;
  return nullptr;
}

Eigen::Vector3d default_verify_tolerance(const math::SensorSpec& sensor) {
  const auto reading = math::reading_uncertainty(sensor);
  const double k = 3 * std::sqrt(2.0);
  return {k * reading.level_deg(), k * reading.level_deg(), k * reading.heading_deg()};
}

namespace {

class Runner {
 public:
  Runner(const Procedure& procedure, RigOps& ops, const RunOptions& options)
      : procedure_(procedure), ops_(ops), options_(options), calc_(options, record_) {}

  RunRecord run() {
    record_.procedure = procedure_.name;
    record_.file = procedure_.file;
    record_.parameters = procedure_.parameter_values();
    record_.started = Clock::now();

    bool stopped = false;
    std::string stop_why;
    for (auto phase : {Phase::setup, Phase::main}) {
      const auto& steps = procedure_.steps(phase);
      for (std::size_t i = 0; i < steps.size(); ++i) {
        if (!stopped && ops_.abort_requested()) {
          aborted_ = true;
          if (abort_reason_.empty()) abort_reason_ = "aborted by the operator";
          stopped = true;
          stop_why = "not run: the run was aborted";
        }
        if (stopped) {
          skip(phase, i, steps[i], stop_why);
          continue;
        }
        const auto& rec = run_step(phase, i, steps[i]);
        if (rec.outcome == StepOutcome::aborted) {
          stopped = true;
          stop_why = "not run: the run was aborted";
        } else if ((rec.outcome == StepOutcome::fail || rec.outcome == StepOutcome::error) &&
                   steps[i].stop_on_failure.value_or(procedure_.stop_on_failure)) {
          stopped = true;
          stop_why = "not run: step '" + rec.name + "' " +
                     (rec.outcome == StepOutcome::fail ? "failed" : "errored");
        }
      }
    }
    const auto& teardown = procedure_.steps(Phase::teardown);
    for (std::size_t i = 0; i < teardown.size(); ++i)
      run_step(Phase::teardown, i, teardown[i]);

    auto stopped_table = ops_.stop_table();
    record_.stop_table_called = true;
    if (!stopped_table && first_problem_.empty())
      first_problem_ = "stopping the table at the end: " + stopped_table.error().message();
    if (!stopped_table && !aborted_) had_error_ = true;

    calc_.finish();
    record_.finished = Clock::now();
    if (aborted_) {
      record_.outcome = Outcome::aborted;
      record_.reason = abort_reason_;
    } else if (had_error_) {
      record_.outcome = Outcome::error;
      record_.reason = first_problem_;
    } else if (had_fail_) {
      record_.outcome = Outcome::fail;
      record_.reason = first_problem_;
    } else {
      record_.outcome = Outcome::pass;
    }
    return std::move(record_);
  }

 private:
  StepRecord begin(Phase phase, std::size_t index, const Step& step) {
    StepRecord rec;
    rec.phase = phase;
    rec.index = index;
    rec.name = step.name;
    rec.kind = std::string(step.kind());
    rec.where = step.where;
    rec.started = Clock::now();
    return rec;
  }
  std::string label(const StepRecord& rec) const {
    return std::string(to_string(rec.phase)) + "/" + std::to_string(rec.index + 1) + " " + rec.name;
  }
  void skip(Phase phase, std::size_t index, const Step& step, const std::string& why) {
    auto rec = begin(phase, index, step);
    rec.finished = rec.started;
    rec.outcome = StepOutcome::skipped;
    rec.message = why;
    finish(std::move(rec));
  }
  const StepRecord& finish(StepRecord rec) {
    rec.finished = Clock::now();
    if (rec.outcome == StepOutcome::pass) {
      for (const auto& m : rec.measurements)
        if (!m.pass) {
          rec.outcome = StepOutcome::fail;
          if (rec.message.empty()) rec.message = describe_failure(m);
          break;
        }
    }
    switch (rec.outcome) {
      case StepOutcome::fail:
        had_fail_ = true;
        break;
      case StepOutcome::error:
        had_error_ = true;
        break;
      case StepOutcome::aborted:
        aborted_ = true;
        if (abort_reason_.empty()) abort_reason_ = label(rec) + ": " + rec.message;
        break;
      default:
        break;
    }
    if ((rec.outcome == StepOutcome::fail || rec.outcome == StepOutcome::error) &&
        first_problem_.empty())
      first_problem_ = label(rec) + ": " + rec.message;
    record_.steps.push_back(std::move(rec));
    if (options_.on_step) options_.on_step(record_.steps.back());
    return record_.steps.back();
  }
  static std::string describe_failure(const Measurement& m) {
    std::string value =
        m.value.is_number() ? number_text::significant(m.value.get<double>(), 6) : m.value.dump();
    if (!m.expected.is_null())
      return m.name + " " + value + " differs from the expected " +
             (m.expected.is_number() ? number_text::significant(m.expected.get<double>(), 6)
                                     : m.expected.dump());
    std::string out = m.name + " " + value + (m.unit.empty() ? "" : " " + m.unit);
    if (m.low && m.high)
      return out + " is outside [" + number_text::significant(*m.low, 6) + ", " +
             number_text::significant(*m.high, 6) + "]";
    if (m.high) return out + " is above the limit " + number_text::significant(*m.high, 6);
    if (m.low) return out + " is below the limit " + number_text::significant(*m.low, 6);
    return out;
  }
  /// Fills the step from a failed rig call.
  void failed_call(StepRecord& rec, const Error& error) {
    rec.outcome = error == Errc::aborted ? StepOutcome::aborted : StepOutcome::error;
    rec.message = error.message();
  }
  void learn_identity() {
    if (record_.ins) return;
    if (auto id = ops_.ins_identity()) record_.ins = *id;
  }

  const StepRecord& run_step(Phase phase, std::size_t index, const Step& step) {
    auto rec = begin(phase, index, step);
    ops_.report_progress({label(rec), 0, "running"});
    rec.outcome = StepOutcome::pass;
    std::visit([&](const auto& action) { this->act(action, rec); }, step.action);
    ops_.report_progress({label(rec), 1, std::string(to_string(rec.outcome))});
    return finish(std::move(rec));
  }

  void act(const PowerStep& s, StepRecord& rec) {
    if (auto r = ops_.set_ins_power(s.on); !r) failed_call(rec, r.error());
  }
  void act(const DrivesStep& s, StepRecord& rec) {
    if (auto r = ops_.set_drives(s.on); !r) failed_call(rec, r.error());
  }
  void act(const WaitInsStep& s, StepRecord& rec) {
    const auto t0 = Clock::now();
    if (auto r = ops_.wait_ins(s.until, s.timeout); !r) return failed_call(rec, r.error());
    rec.measurements.push_back(
        Measurement::at_most("wait_s", std::chrono::duration<double>(Clock::now() - t0).count(),
                             s.timeout.count(), "s"));
    learn_identity();
  }
  void act(const MoveStep& s, StepRecord& rec) {
    on_fixture_.clear();  // the housing is on the table: a fixture's next station places it
    fixture_capture_.reset();
    auto r = s.pose ? ops_.move_pose(*s.pose, s.options) : ops_.move_axes(*s.axes, s.options);
    if (!r) failed_call(rec, r.error());
  }
  void act(const SettleStep& s, StepRecord& rec) {
    auto r = ops_.settle(s.options);
    if (!r) return failed_call(rec, r.error());
    rec.measurements.push_back(
        Measurement::at_most("spread_deg", r->spread_deg, s.options.spread_deg, "deg"));
    rec.measurements.push_back(
        Measurement::at_most("took_s", r->took.count(), s.options.timeout.count(), "s"));
  }
  void act(const CaptureStep& s, StepRecord& rec) {
    auto r = ops_.capture(s.options);
    if (!r) return failed_call(rec, r.error());
    CaptureResult capture = std::move(*r);
    if (capture.name.empty()) capture.name = s.options.name;
    if (fixture_capture_) {
      // On a fixture the table's pose says nothing: the pose is the one the operator was asked
      // for, and the capture says on what.
      capture.fixture = fixture_capture_->first;
      capture.pose = math::dcm_from_euler(fixture_capture_->second);
    }
    const double total = double(capture.samples + capture.lost);
    rec.measurements.push_back(Measurement::count_at_least("samples", capture.samples, 1));
    rec.measurements.push_back(Measurement::at_most(
        "lost_fraction", total > 0 ? capture.lost / total : 1.0, s.options.max_lost_fraction, ""));
    // At a rate the attitude turns: its spread says nothing (the raw IMU means are the data).
    capture.rotation = s.options.rotate;
    if (!s.options.rotate)
      rec.measurements.push_back(
          Measurement::at_most("spread_deg", capture.spread_deg, s.max_spread_deg, "deg"));
    if (s.options.until_sigma_deg) judge_precision(s.options, capture, rec);
    record_.captures.push_back(std::move(capture));
  }
  /// An until-sigma capture ended at max_s, or with a mean less precise than asked: it fails
  /// with the sigma it reached on each axis and what to do.
  void judge_precision(const CaptureOptions& o, const CaptureResult& capture, StepRecord& rec) {
    const double limit = *o.until_sigma_deg;
    static constexpr const char* kAxes[] = {"roll", "pitch", "yaw"};
    bool reached = capture.mean_sigma_deg.has_value();
    for (int k = 0; k < 3; ++k) {
      const double v = capture.mean_sigma_deg ? (*capture.mean_sigma_deg)[k] : 0;
      if (capture.mean_sigma_deg)
        rec.measurements.push_back(
            Measurement::at_most(std::string("mean_sigma_") + kAxes[k] + "_deg", v, limit, "deg"));
      reached = reached && v <= limit;
    }
    const double took = std::chrono::duration<double>(capture.finished - capture.started).count();
    // Recorded, not limited: a capture the max_s timer ended may run a few ms over it.
    rec.measurements.push_back(Measurement{.name = "duration_s",
                                           .value = took,
                                           .unit = "s",
                                           .low = {},
                                           .high = {},
                                           .expected = nullptr});
    if (reached || !rec.message.empty()) return;
    if (!capture.mean_sigma_deg) {
      rec.message = "capture " + capture.name + ": " + std::to_string(capture.samples) +
                    " samples in " + number_text::significant(took, 3) +
                    " s are too few to estimate the standard error of the mean (16 needed); "
                    "raise max_s";
      rec.outcome = StepOutcome::fail;
      return;
    }
    const auto& se = *capture.mean_sigma_deg;
    rec.message = "capture " + capture.name + ": the standard error of the mean reached roll " +
                  number_text::significant(se.x(), 3) + " / pitch " +
                  number_text::significant(se.y(), 3) + " / yaw " +
                  number_text::significant(se.z(), 3) + " deg in " +
                  number_text::significant(took, 3) + " s (" + std::to_string(capture.samples) +
                  " samples), not until_sigma_deg " + number_text::significant(limit, 6) +
                  " on every axis; raise max_s, or check the rig for vibration (sample std " +
                  number_text::significant(capture.std_deg.x(), 3) + " / " +
                  number_text::significant(capture.std_deg.y(), 3) + " / " +
                  number_text::significant(capture.std_deg.z(), 3) + " deg)";
    rec.outcome = StepOutcome::fail;
  }
  void act(const PromptStep& s, StepRecord& rec) {
    if (!s.fixture) {
      ask(s, s.text, rec);
      return;
    }
    // A station on a manual fixture: prompt until the INS shows the turn it asked for.
    const FixtureCheck& f = *s.fixture;
    const auto previous = on_fixture_.find(f.fixture);
    const bool placing = previous == on_fixture_.end();
    const double expected =
        placing ? 0
                : math::rotation_angle_deg(math::quaternion_from_euler(previous->second.pose),
                                           math::quaternion_from_euler(f.pose));
    std::string text = s.text;
    for (int attempt = 1;; ++attempt) {
      if (!ask(s, text, rec)) return;
      if (auto r = ops_.wait_ins(f.until, f.wait_timeout); !r) return failed_call(rec, r.error());
      auto settled = ops_.settle(f.settle);
      std::string why;
      if (!settled) {
        if (settled.error() != Errc::timeout) return failed_call(rec, settled.error());
        why = "the INS did not hold still after the answer (" + settled.error().message() +
              "): let go of it and confirm again";
      } else if (!settled->mean) {
        rec.outcome = StepOutcome::error;
        rec.message =
            "the rig does not report the INS's attitude when it settles, so the turn on "
            "fixture " +
            f.fixture + " cannot be checked";
        return;
      } else if (!placing) {
        const double turned = math::rotation_angle_deg(previous->second.attitude, *settled->mean);
        rec.measurements.push_back(Measurement::within(
            "turned_deg", turned, expected - f.tolerance_deg, expected + f.tolerance_deg, "deg"));
        if (rec.measurements.back().pass) {
          on_fixture_[f.fixture] = {f.pose, *settled->mean};
          fixture_capture_ = {f.fixture, f.pose};
          return;
        }
        rec.measurements.pop_back();
        why = "the INS turned " + number_text::fixed(turned, 1) + " deg, not about " +
              number_text::significant(expected, 6) + ": " +
              (turned < expected ? "turn it" : "put it back in its pose") + " and confirm again";
      } else {
        on_fixture_[f.fixture] = {f.pose, *settled->mean};
        fixture_capture_ = {f.fixture, f.pose};
        return;
      }
      ops_.report_progress({label(rec), 0, why});
      if (attempt >= f.max_prompts) {
        rec.outcome = StepOutcome::fail;
        rec.message = why.substr(0, why.find(": ")) + ", after " + std::to_string(attempt) +
                      " prompts (max_prompts)";
        return;
      }
      text = why + ". " + s.text;
    }
  }
  /// Shows one prompt and records the answer; false when the step ends here (no answer, or the
  /// operator aborted).
  bool ask(const PromptStep& s, const std::string& text, StepRecord& rec) {
    PromptRecord prompt{
        .step = std::string(to_string(rec.phase)) + "/" + std::to_string(rec.index + 1),
        .name = rec.name,
        .text = text,
        .picture = s.picture,
        .answer = {}};
    auto a = ops_.prompt({.step = prompt.step,
                          .name = rec.name,
                          .text = text,
                          .picture = s.picture,
                          .picture_path = s.picture_path,
                          .timeout = s.timeout,
                          .fixture = s.fixture ? s.fixture->fixture : std::string(),
                          .pose = s.fixture ? std::optional(s.fixture->pose) : std::nullopt});
    if (!a) {
      failed_call(rec, a.error());
      return false;
    }
    std::erase_if(rec.measurements,
                  [](const Measurement& m) { return m.name == "answer" || m.name == "waited_s"; });
    rec.measurements.push_back(Measurement{.name = "answer",
                                           .value = a->confirmed ? "confirm" : "abort",
                                           .unit = "",
                                           .low = {},
                                           .high = {},
                                           .expected = nullptr});
    rec.measurements.push_back(Measurement::at_most(
        "waited_s", std::chrono::duration<double>(a->answered - a->opened).count(),
        s.timeout.count(), "s"));
    if (!a->confirmed) {
      rec.outcome = StepOutcome::aborted;
      rec.message = "the operator aborted the run at this prompt (" +
                    (a->by.empty() ? std::string("unknown client") : a->by) + ")" +
                    (a->note.empty() ? "" : ": " + a->note);
    }
    const bool confirmed = a->confirmed;
    prompt.answer = std::move(*a);
    record_.prompts.push_back(std::move(prompt));
    return confirmed;
  }
  void act(const ComputeStep& s, StepRecord& rec) { calc_.compute(s, rec); }
  void act(const EstimateStep& s, StepRecord& rec) { calc_.estimate(s, rec); }
  void act(const VerifyStep& s, StepRecord& rec) { calc_.verify(s, rec); }
  void act(const ReportStep& s, StepRecord& rec) { calc_.report(s, rec); }
  void act(const PowerCycleStep& s, StepRecord& rec) {
    if (auto r = ops_.power_cycle(s.off, s.boot_timeout); !r) failed_call(rec, r.error());
  }

  void act(const UploadStep& s, StepRecord& rec) {
    learn_identity();
    UploadPlan plan;
    plan.limit_deg = s.limit_deg.value_or(options_.misalignment_limit_deg);
    plan.off = s.off;
    plan.boot_timeout = s.boot_timeout;
    if (s.disable) {
      plan.from = "(disable)";
      plan.set = {0, 0, 0, false};
      if (s.disable_sensors)
        for (const char* key : {"gyro", "accel"})
          plan.blocks.push_back({key, ins::default_values(*ins::parameter_block(key))});
    } else if (s.set || !s.blocks.empty()) {
      plan.from = s.from.empty() ? "(set)" : s.from;
      plan.write_misalignment = s.set.has_value();
      if (s.set) plan.set = *s.set;
      plan.blocks = s.blocks;
    } else if (const auto* imu = record_.imu_estimate(s.from); imu && imu->gyro_box) {
      // The validator refuses it too: a rate test's gyro terms are against the housing.
      rec.outcome = StepOutcome::error;
      rec.message = "upload: '" + s.from + "' is a gyro-rate-transfer estimate, which is not " +
                    "uploaded (docs/procedures.md, gyro-rate-transfer)";
      return;
    } else if (imu) {
      // The sensors' calibration: the accelerometers' bias, scale factor and non-orthogonality,
      // the gyros' bias (their scale factor and misalignment nominal: a rate test measures
      // them); the misalignment set is left as it is.
      calc_.note_upload(s.from);
      plan.from = s.from;
      plan.write_misalignment = false;
      math::TriadErrors gyro;
      gyro.bias = imu->gyro_bias;
      plan.blocks.push_back(
          {"gyro", ins::block_from_triad(*ins::parameter_block("gyro"), gyro, true)});
      plan.blocks.push_back(
          {"accel", ins::block_from_triad(*ins::parameter_block("accel"), imu->accel, true)});
    } else {
      calc_.note_upload(s.from);
      plan.from = s.from;
      auto refuse = [&](std::string message) {
        rec.outcome = StepOutcome::error;
        rec.message = message;
        UploadRecord up;
        up.from = s.from;
        up.message = std::move(message);
        record_.uploads.push_back(std::move(up));
      };
      const ResultRecord* source = nullptr;
      if (s.from == kBestResult) {
        source = calc_.best(rec);
        if (!source) {
          UploadRecord up;
          up.from = std::string(kBestResult);
          up.message = rec.message;
          record_.uploads.push_back(std::move(up));
          return;
        }
        plan.from = source->name;
      } else {
        source = record_.result(s.from);
      }
      if (!source) return refuse("'" + s.from + "' has no result: its step did not produce one");
      const auto& m = source->result.misalignment_deg;
      if (!m.roll || !m.pitch || !m.yaw)
        return refuse("'" + s.from + "' does not give all three axes");
      plan.set = {*m.roll, *m.pitch, *m.yaw, true};
    }
    auto up = upload_parameter_set(ops_, plan, rec.measurements);
    if (up.outcome != StepOutcome::pass) {
      rec.outcome = up.outcome;
      rec.message = up.message;
    }
    record_.uploads.push_back(std::move(up.record));
  }

  const Procedure& procedure_;
  RigOps& ops_;
  const RunOptions& options_;
  RunRecord record_;
  Calculator calc_;
  bool aborted_ = false, had_error_ = false, had_fail_ = false;
  std::string abort_reason_, first_problem_;
  /// Per manual fixture: the pose of its last station and the INS's attitude there, what the
  /// next station's turn is checked against.
  struct OnFixture {
    math::Euler pose;
    Eigen::Quaterniond attitude;
  };
  std::map<std::string, OnFixture> on_fixture_;
  /// The fixture and pose of the captures after a fixture station's prompt passed, until the
  /// next move (as the validator counts them).
  std::optional<std::pair<std::string, math::Euler>> fixture_capture_;
};

}  // namespace

RunRecord run_procedure(const Procedure& procedure, RigOps& ops, const RunOptions& options) {
  return Runner(procedure, ops, options).run();
}

Result<nlohmann::json> recompute_results(const Procedure& procedure,
                                         const std::map<std::string, CaptureResult>& captures,
                                         const RunOptions& options) {
  RunRecord record;
  record.procedure = procedure.name;
  Calculator calc(options, record);
  // A run that ended early (aborted, failed) took the captures up to where it stopped: the
  // results are recomputed as far as it got, as the run computed them.
  std::string stopped_before;
  for (auto phase : {Phase::setup, Phase::main, Phase::teardown}) {
    if (!stopped_before.empty()) break;
    for (const auto& step : procedure.steps(phase)) {
      if (const auto* c = std::get_if<CaptureStep>(&step.action)) {
        const auto found = captures.find(c->options.name);
        if (found == captures.end()) {
          stopped_before = c->options.name;
          break;
        }
        record.captures.push_back(found->second);
        record.captures.back().name = c->options.name;
        record.captures.back().rotation = c->options.rotate;
        continue;
      }
      StepRecord rec;
      rec.name = step.name;
      rec.outcome = StepOutcome::pass;
      if (const auto* s = std::get_if<ComputeStep>(&step.action)) calc.compute(*s, rec);
      if (const auto* s = std::get_if<EstimateStep>(&step.action)) calc.estimate(*s, rec);
      if (const auto* s = std::get_if<VerifyStep>(&step.action)) calc.verify(*s, rec);
      if (const auto* s = std::get_if<ReportStep>(&step.action)) calc.report(*s, rec);
      if (const auto* s = std::get_if<UploadStep>(&step.action))
        if (!s->disable) calc.note_upload(s->from);
    }
  }
  calc.finish();
  auto out = to_computed_json(record);
  out["stopped_before_capture"] =
      stopped_before.empty() ? nlohmann::json(nullptr) : nlohmann::json(stopped_before);
  return out;
}

}  // namespace rig::procedure
