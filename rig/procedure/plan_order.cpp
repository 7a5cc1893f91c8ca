#include <algorithm>
#include <numeric>

#include "rig/procedure/plan_parts.hpp"

namespace rig::procedure::plan_detail {

namespace {

struct Station {
  std::size_t first = 0, last = 0;  // main step indices, inclusive
  std::string name;                 // the capture's
  math::AxisAngles target;
  double speed = 0, accel = 0;
};

struct Run {
  std::vector<Station> stations;
  math::AxisAngles start;       // the axes before the run
  std::optional<Station> next;  // the move after the run, if it comes before a capture
  bool last_fixed = false;      // a capture without a move follows: keep the last
};

bool is_prep(const Step& s) {
  return std::holds_alternative<WaitInsStep>(s.action) ||
         std::holds_alternative<SettleStep>(s.action);
}

std::vector<Run> station_runs(const Procedure& p, const PlanOptions& o) {
  std::vector<Run> runs;
  const auto& steps = p.main;
  math::AxisAngles axes = reported(o.start_axes, o.limits);
  for (const auto& s : p.setup)
    if (const auto* m = std::get_if<MoveStep>(&s.action))
      if (auto t = move_target(*m, o.limits)) axes = reported(*t, o.limits);
  Run current;
  current.start = axes;
  auto close = [&](std::size_t at) {
    if (current.stations.size() >= 2) {
      // What follows: the next move (its travel depends on where the run ends) or a capture at
      // the run's last pose.
      for (std::size_t j = at; j < steps.size(); ++j) {
        if (std::holds_alternative<CaptureStep>(steps[j].action)) {
          current.last_fixed = true;
          break;
        }
        if (const auto* m = std::get_if<MoveStep>(&steps[j].action)) {
          if (auto t = move_target(*m, o.limits))
            current.next = Station{j, j, "", *t, speed_of(*m, o.limits), accel_of(*m, o.limits)};
          break;
        }
      }
      runs.push_back(current);
    }
    current = Run{};
    current.start = axes;
  };
  std::size_t i = 0;
  while (i < steps.size()) {
    const auto* m = std::get_if<MoveStep>(&steps[i].action);
    std::size_t j = i + 1;
    while (m && j < steps.size() && is_prep(steps[j]))
      ++j;
    const bool station =
        m && j < steps.size() && std::holds_alternative<CaptureStep>(steps[j].action);
    auto target = m ? move_target(*m, o.limits) : Result<math::AxisAngles>(math::AxisAngles{});
    if (station && target) {
      current.stations.push_back({i, j, std::get<CaptureStep>(steps[j].action).options.name,
                                  reported(*target, o.limits), speed_of(*m, o.limits),
                                  accel_of(*m, o.limits)});
      axes = reported(*target, o.limits);
      i = j + 1;
      continue;
    }
    close(i);
    if (m && target) axes = reported(*target, o.limits);
    ++i;
    current.start = axes;
  }
  close(steps.size());
  return runs;
}

double travel_s(const Run& run, const std::vector<std::size_t>& order, const PlanOptions& o) {
  math::AxisAngles at = run.start;
  double total = 0;
  for (auto k : order) {
    const auto& s = run.stations[k];
    total += move_time(at, s.target, s.speed, s.accel, o.limits).profile_s;
    at = s.target;
  }
  if (run.next)
    total += move_time(at, run.next->target, run.next->speed, run.next->accel, o.limits).profile_s;
  return total;
}

std::vector<std::size_t> best_order(const Run& run, const PlanOptions& o, std::string& search) {
  const std::size_t n = run.stations.size();
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  // The free stations: all, or all but the last one when the run must end where it ends.
  const std::size_t free = run.last_fixed ? n - 1 : n;
  auto cost = [&](const std::vector<std::size_t>& ord) { return travel_s(run, ord, o); };
  std::vector<std::size_t> best = order;
  double best_cost = cost(order);
  if (free <= 8) {
    std::size_t count = 0;
    do {
      ++count;
      const double c = cost(order);
      if (c < best_cost - 1e-9) best_cost = c, best = order;
    } while (std::next_permutation(order.begin(), order.begin() + static_cast<long>(free)));
    search = "all " + std::to_string(count) + " orders";
    return best;
  }
  // The nearest neighbour search costs O(n^2): beyond kOrderStations the order stays as written
  // (a plan's cost stays linear in the procedure's length).
  constexpr std::size_t kOrderStations = 2000;
  if (free > kOrderStations) {
    search = "as written: the search takes runs of up to " + std::to_string(kOrderStations) +
             " stations, this one has " + std::to_string(free);
    return order;
  }
  // Nearest neighbour from the run's start, then 2-opt (segment reversals) until no gain.
  std::vector<std::size_t> nn;
  std::vector<bool> taken(n, false);
  math::AxisAngles at = run.start;
  for (std::size_t step = 0; step < free; ++step) {
    std::size_t pick = 0;
    double pick_s = kInf;
    for (std::size_t k = 0; k < free; ++k) {
      if (taken[k]) continue;
      const auto& s = run.stations[k];
      const double t = move_time(at, s.target, s.speed, s.accel, o.limits).profile_s;
      if (t < pick_s) pick_s = t, pick = k;
    }
    taken[pick] = true;
    nn.push_back(pick);
    at = run.stations[pick].target;
  }
  if (run.last_fixed) nn.push_back(n - 1);
  double nn_cost = cost(nn);
  // 2-opt costs O(n^3) a pass: beyond kTwoOptStations the nearest neighbour order stands (the
  // daemon answers procedure.plan on its event loop).
  constexpr std::size_t kTwoOptStations = 100;
  search = free <= kTwoOptStations ? "nearest neighbour + 2-opt" : "nearest neighbour";
  for (bool improved = free <= kTwoOptStations; improved;) {
    improved = false;
    for (std::size_t a = 0; a + 1 < free; ++a)
      for (std::size_t b = a + 1; b < free; ++b) {
        auto trial = nn;
        std::reverse(trial.begin() + static_cast<long>(a),
                     trial.begin() + static_cast<long>(b) + 1);
        const double c = cost(trial);
        if (c < nn_cost - 1e-9) nn = std::move(trial), nn_cost = c, improved = true;
      }
  }
  return nn_cost < best_cost ? nn : best;
}

// The main phase with the stations of every run in the given orders.
Procedure reordered(const Procedure& p, const std::vector<Run>& runs,
                    const std::vector<std::vector<std::size_t>>& orders) {
  Procedure q = p;
  for (std::size_t r = 0; r < runs.size(); ++r) {
    const auto& st = runs[r].stations;
    std::vector<Step> block;
    for (auto k : orders[r])
      for (std::size_t i = st[k].first; i <= st[k].last; ++i)
        block.push_back(p.main[i]);
    std::copy(block.begin(), block.end(), q.main.begin() + static_cast<long>(st.front().first));
  }
  return q;
}

}  // namespace

void suggest_order(const Procedure& procedure, const PlanOptions& options, Plan& plan) {
  const auto runs = station_runs(procedure, options);
  std::vector<std::vector<std::size_t>> orders;
  for (const auto& r : runs) {
    OrderSuggestion s;
    std::vector<std::size_t> identity(r.stations.size());
    std::iota(identity.begin(), identity.end(), 0);
    auto order = best_order(r, options, s.search);
    for (auto k : identity)
      s.before.push_back(r.stations[k].name);
    for (auto k : order)
      s.after.push_back(r.stations[k].name);
    s.travel_before_s = travel_s(r, identity, options);
    s.travel_after_s = travel_s(r, order, options);
    plan.order.push_back(std::move(s));
    orders.push_back(std::move(order));
  }
  plan.ordered_total_s = time_of(reordered(procedure, runs, orders), options).total;
}

}  // namespace rig::procedure::plan_detail
