#include "rig/procedure/plan.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "rig/procedure/plan_parts.hpp"

namespace rig::procedure {

using plan_detail::fmt;
using plan_detail::json;
using plan_detail::label_of;
using plan_detail::time_of;

Result<Plan> plan_procedure(const Procedure& procedure, const PlanOptions& options) {
  Plan plan;
  plan.procedure = procedure.name;
  plan.file = procedure.file;
  plan.against = options.against;
  plan.timing = options.timing;

  auto timing = time_of(procedure, options);
  plan.steps = std::move(timing.steps);
  plan.notes = std::move(timing.notes);
  plan.total_s = timing.total;
  plan.move_s = timing.move;
  plan.ins_s = timing.ins;
  plan.settle_s = timing.settle;
  plan.capture_s = timing.capture;
  plan.other_s = timing.other;
  plan.operator_s = timing.operator_time;
  plan.machine_s = plan.total_s - plan.operator_s;
  plan.prompts = timing.prompts;
  plan.ordered_total_s = plan.total_s;
  if (!options.sigmas) return plan;
  if (auto sigmas = plan_detail::predict_sigmas(procedure, options, plan); !sigmas)
    return sigmas.error();
  if (options.order) plan_detail::suggest_order(procedure, options, plan);
  return plan;
}

Planned plan_file(const std::string& path, const Overrides& overrides, const PlanOptions& options) {
  Planned out;
  auto v = validate_file(path, overrides, options.limits);
  if (!v.ok()) {
    out.diagnostics = std::move(v.diagnostics);
    if (out.diagnostics.empty()) out.diagnostics.push_back({path, 0, "the procedure did not load"});
    return out;
  }
  auto plan = plan_procedure(*v.procedure, options);
  if (!plan) {
    out.diagnostics.push_back({path, 0, plan.error().message()});
    return out;
  }
  out.plan = std::move(*plan);
  return out;
}

namespace {

json axes_json(const math::AxisValues& v) {
  auto one = [](const std::optional<double>& x) { return x ? json(*x) : json(nullptr); };
  return {{"roll", one(v.roll)}, {"pitch", one(v.pitch)}, {"yaw", one(v.yaw)}};
}

}  // namespace

json to_json(const Plan& plan) {
  json steps = json::array();
  for (const auto& s : plan.steps)
    steps.push_back({{"phase", std::string(to_string(s.phase))},
                     {"index", s.index},
                     {"name", s.name},
                     {"kind", s.kind},
                     {"line", s.where.line},
                     {"start_s", s.start_s},
                     {"duration_s", s.duration_s},
                     {"detail", s.detail}});
  json sigma = json::object();
  for (const auto& s : plan.sigmas) {
    json e = axes_json(s.sigma_deg);
    e["method"] = s.method;
    sigma[s.result] = std::move(e);
  }
  json imu = json::object();
  for (const auto& s : plan.imu_sigmas)
    imu[s.result][s.parameter] = {{"sigma", s.sigma},
                                  {"unit", s.unit},
                                  {"tolerance", s.tolerance ? json(*s.tolerance) : json(nullptr)}};
  json poses = json::array();
  for (const auto& p : plan.poses) {
    json changes = json::array();
    for (const auto& c : p.changes)
      changes.push_back({{"result", c.result},
                         {"axis", c.axis},
                         {"sigma_deg", c.sigma_deg},
                         {"without_deg", c.without_deg ? json(*c.without_deg) : json(nullptr)},
                         {"result_lost", c.result_lost}});
    poses.push_back({{"capture", p.capture}, {"changes", std::move(changes)}});
  }
  json order = json::array();
  for (const auto& o : plan.order)
    order.push_back({{"before", o.before},
                     {"after", o.after},
                     {"travel_before_s", o.travel_before_s},
                     {"travel_after_s", o.travel_after_s},
                     {"saving_s", o.saving_s()},
                     {"search", o.search}});
  return {{"procedure", plan.procedure},
          {"file", plan.file},
          {"against", plan.against},
          {"total_s", plan.total_s},
          {"by_kind",
           {{"move_s", plan.move_s},
            {"ins_s", plan.ins_s},
            {"settle_s", plan.settle_s},
            {"capture_s", plan.capture_s},
            {"other_s", plan.other_s},
            {"operator_s", plan.operator_s}}},
          {"machine_s", plan.machine_s},
          {"operator_s", plan.operator_s},
          {"prompts", plan.prompts},
          {"steps", std::move(steps)},
          {"sigma_deg", std::move(sigma)},
          {"imu_sigma", std::move(imu)},
          {"best", plan.best.empty() ? json(nullptr) : json(plan.best)},
          {"poses", std::move(poses)},
          {"order", std::move(order)},
          {"ordered_total_s", plan.ordered_total_s},
          {"timing",
           {{"ins_boot_s", plan.timing.ins_boot_s},
            {"ins_align_s", plan.timing.ins_align_s},
            {"in_position_s", plan.timing.in_position_s},
            {"source", plan.timing.source}}},
          {"notes", plan.notes}};
}

std::string to_text(const Plan& plan) {
  std::string out = "Plan of " + plan.procedure + " (" + plan.file + "), against " + plan.against +
                    "; nothing moves\n";
  auto source = [&](const char* key) {
    auto it = plan.timing.source.find(key);
    return it == plan.timing.source.end() ? std::string("default") : it->second;
  };
  out += fmt("  INS boot %.2f s", plan.timing.ins_boot_s) + " (" + source("ins_boot_s") + "), " +
         fmt("alignment %.1f s", plan.timing.ins_align_s) + " (" + source("ins_align_s") + "), " +
         fmt("in position %.2f s", plan.timing.in_position_s) + " (" + source("in_position_s") +
         ")\n\n";
  out += "Duration (predicted)          start      time  step\n";
  std::size_t skipped = 0;
  for (const auto& s : plan.steps) {
    if (s.detail.rfind("skipped: ", 0) == 0) {
      if (skipped++ == 0) out += "  ... " + s.detail + '\n';
      continue;
    }
    if (s.duration_s < 0.005 && s.detail.empty()) continue;
    char line[256];
    std::snprintf(line, sizeof line, "  %-26s %7.1f s %7.2f s  %s",
                  label_of(s.phase, s.index).c_str(), s.start_s, s.duration_s, s.name.c_str());
    out += line;
    if (!s.detail.empty()) out += " [" + s.detail + "]";
    out += '\n';
  }
  out += fmt("  total %.1f s", plan.total_s) +
         fmt(" (%.0f min %.0f s): ", std::floor(plan.total_s / 60),
             plan.total_s - 60 * std::floor(plan.total_s / 60)) +
         fmt("moves %.1f s, INS boot/alignment %.1f s, ", plan.move_s, plan.ins_s) +
         fmt("settle %.1f s, captures %.1f s", plan.settle_s, plan.capture_s) + "\n";
  if (plan.prompts > 0)
    out += fmt("  machine %.1f s, operator %.1f s", plan.machine_s, plan.operator_s) + " (" +
           std::to_string(plan.prompts) + (plan.prompts == 1 ? " prompt" : " prompts") +
           ", as the steps expect; a prompt waits at most its timeout_s)\n";
  for (const auto& n : plan.notes)
    out += "  note: " + n + '\n';

  auto cell = [](const std::optional<double>& v) {
    return v ? fmt("%8.4f", *v) : std::string("       -");
  };
  if (!plan.sigmas.empty()) {
    out += "\nPredicted 1-sigma (deg)                roll    pitch      yaw\n";
    for (const auto& s : plan.sigmas) {
      char name[64];
      std::snprintf(name, sizeof name, "  %-36s", (s.result + " (" + s.method + ")").c_str());
      out += name + cell(s.sigma_deg.roll) + " " + cell(s.sigma_deg.pitch) + " " +
             cell(s.sigma_deg.yaw) + '\n';
    }
    if (!plan.best.empty()) out += "  final / best: " + plan.best + '\n';
  }
  if (!plan.imu_sigmas.empty()) {
    out += "\nPredicted 1-sigma of the sensors' errors (U = 2 sigma against the tolerance)\n";
    std::string result;
    for (const auto& s : plan.imu_sigmas) {
      if (s.result != result) out += "  " + (result = s.result) + ":\n";
      char line[160];
      std::snprintf(line, sizeof line, "    %-28s %10.4f %-6s", s.parameter.c_str(), s.sigma,
                    s.unit.c_str());
      out += line;
      if (s.tolerance)
        out += fmt("  tolerance %g", *s.tolerance) +
               (2 * s.sigma > *s.tolerance ? " (U above it: a longer capture_s lowers it)" : "");
      out += '\n';
    }
  }
  if (!plan.poses.empty()) {
    out += "\nWhat each pose contributes (1-sigma without it)\n";
    for (const auto& p : plan.poses) {
      std::string line = "  " + p.capture + ":";
      if (p.changes.empty()) line += " nothing changes by more than 0.5 %";
      std::map<std::string, std::vector<std::string>> lost;
      std::vector<std::string> parts;
      for (const auto& c : p.changes) {
        if (c.result_lost) {
          lost[c.result].push_back(c.axis);
          continue;
        }
        if (!c.without_deg)
          parts.push_back(c.result + " " + c.axis + " unobservable");
        else
          parts.push_back(c.result + " " + c.axis +
                          fmt(" %.5f -> %.5f", c.sigma_deg, *c.without_deg) +
                          fmt(" (%+.0f %%)", 100 * (*c.without_deg / c.sigma_deg - 1)));
      }
      for (const auto& [result, axes] : lost) {
        std::string a;
        for (const auto& x : axes)
          a += (a.empty() ? "" : ", ") + x;
        parts.insert(parts.begin(), result + " not computable without it (" + a + " unobservable)");
      }
      for (std::size_t i = 0; i < parts.size(); ++i)
        line += (i ? "; " : " ") + parts[i];
      out += line + '\n';
    }
  }
  if (!plan.order.empty()) {
    out += "\nStation order (travel time of the moves)\n";
    for (const auto& o : plan.order) {
      std::string a, b;
      for (const auto& x : o.before)
        a += (a.empty() ? "" : ", ") + x;
      for (const auto& x : o.after)
        b += (b.empty() ? "" : ", ") + x;
      out += "  as written: " + a + fmt(" (%.1f s)\n", o.travel_before_s);
      out += "  best:       " + b + fmt(" (%.1f s", o.travel_after_s) + "; " + o.search + ")\n";
      out += fmt("  saving %.1f s", o.saving_s()) + '\n';
    }
    out += fmt("  total with the new order %.1f s (as written %.1f s); the file is not rewritten\n",
               plan.ordered_total_s, plan.total_s);
  }
  return out;
}

}  // namespace rig::procedure
