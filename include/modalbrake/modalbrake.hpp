#pragma once
/// modalbrake: fast, smooth, predictable braking manoeuvres for robot arms.
/// The pipeline, one header each: result -> limits -> modal -> box_volume -> modal_limits -> profile -> planner
/// (or direct_stop, or critical_stop with knot_plan and math/small_lp) -> prediction.
#include "modalbrake/box_volume.hpp"
#include "modalbrake/input_check.hpp"
#include "modalbrake/limits.hpp"
#include "modalbrake/modal.hpp"
#include "modalbrake/modal_limits.hpp"
#include "modalbrake/result.hpp"
#include "modalbrake/types.hpp"
#include "modalbrake/version.hpp"
#include "modalbrake/instantiations.hpp"
#include "modalbrake/profile.hpp"
#include "modalbrake/brake_io.hpp"
#include "modalbrake/plan_checks.hpp"
#include "modalbrake/planner.hpp"
#include "modalbrake/stop_model.hpp"
#include "modalbrake/direct_stop.hpp"
#include "modalbrake/knot_plan.hpp"
#include "modalbrake/critical_stop.hpp"
#include "modalbrake/prediction.hpp"
#include "modalbrake/path/path_stop.hpp"
