# End to end in CI: `signloc simulate --renderer sign` on a short scenario, then `signloc
# localize` on its log; checks the outputs, the control-point CSV, the plots' axes and units and a
# loose bound on the filter error; then a truncated copy of the log is reported and still
# replayed, and bad inputs give a clear error naming the file. `signloc map` runs on the same log
# (one simulation for both: CI time) and must place the signs it saw near their true poses.
# Run by ctest as tool_localize with -DSIGNLOC -DEMULATOR -DSOURCE_DIR -DWORK_DIR.
set(SCENARIO ${SOURCE_DIR}/tests/data/localize/tiny.yaml)
file(REMOVE_RECURSE ${WORK_DIR})
file(MAKE_DIRECTORY ${WORK_DIR})

include(${SOURCE_DIR}/tests/support/tool_test.cmake)

set(WEIGHTS ${SOURCE_DIR}/data/detector/perceptron.txt)
if(NOT EXISTS ${WEIGHTS})
  # The detector's shipped weights are not in this tree: train small ones (a few seconds).
  set(WEIGHTS ${WORK_DIR}/perceptron.txt)
  run(0 train --frames 150 --background-frames 30 --test-frames 20 -o ${WEIGHTS})
endif()

set(RUN ${WORK_DIR}/run)
run(0 simulate ${SCENARIO} --renderer sign --seed 3 -q -o ${RUN})
set(ARGS --map ${RUN}/map.yaml --calib ${RUN}/calib.yaml --robot ${RUN}/robot.yaml
         --weights ${WEIGHTS} --no-progress)
# --mcap: the Foxglove result, decoded by the npm clients in foxglove_decode_mcap.
run(0 localize ${RUN}/log.mcap ${ARGS} -o ${WORK_DIR}/out --mcap ${WORK_DIR}/out/result.mcap)
message(STATUS "${out}")
expect_match("${out}" "wrote .*result.mcap \\([0-9]+ messages" "result.mcap written")
foreach(f trajectory.tum odometry.tum control_points.csv fig7.svg fig8.svg)
  if(NOT EXISTS ${WORK_DIR}/out/${f})
    message(FATAL_ERROR "localize did not write ${f}")
  endif()
endforeach()
expect_match("${out}" "error_filter_m" "printed control-point table")

# control_points.csv: header + G, C, D, each error a number; the filter's below a loose bound.
file(STRINGS ${WORK_DIR}/out/control_points.csv lines)
list(LENGTH lines n)
if(NOT n EQUAL 4)
  message(FATAL_ERROR "control_points.csv: ${n} lines, expected header + 3:\n${lines}")
endif()
list(GET lines 0 header)
expect_match("${header}" "^name,t,error_filter_m,error_odometry_m$" "control_points.csv header")
list(SUBLIST lines 1 -1 rows)
foreach(row ${rows})
  expect_match("${row}" "^[A-L],[0-9.]+,[0-9.]+,[0-9.]+$" "control_points.csv row")
  string(REPLACE "," ";" cols "${row}")
  list(GET cols 2 e_filter)
  if(e_filter GREATER 0.5)
    message(FATAL_ERROR "filter error ${e_filter} m > 0.5 m at ${row}")
  endif()
endforeach()

# The plots name their axes with units.
file(READ ${WORK_DIR}/out/fig7.svg fig7)
expect_match("${fig7}" "x \\[m\\]" "fig7 x axis")
expect_match("${fig7}" "y \\[m\\]" "fig7 y axis")
file(READ ${WORK_DIR}/out/fig8.svg fig8)
expect_match("${fig8}" "time \\[s\\]" "fig8 time axis")
expect_match("${fig8}" "error \\[m\\]" "fig8 error axis")

# estimates.csv: the header, then t, x, y, yaw, 9 covariance entries, state, modes per row; fig8
# shades the 2-sigma band; the residual statistics are printed.
file(STRINGS ${WORK_DIR}/out/estimates.csv est LIMIT_COUNT 3)
list(GET est 0 header)
expect_match("${header}"
             "^t_s,x_m,y_m,yaw_rad,c_xx,c_xy,c_xt,c_yx,c_yy,c_yt,c_tx,c_ty,c_tt,state,modes$"
             "estimates.csv header")
list(GET est 2 row)
expect_match("${row}" "^[-0-9.e+]+(,[-0-9.e+]+)+,(initializing|ambiguous|tracking|lost),[0-9]+$"
             "estimates.csv row")
string(REPLACE "," ";" cols "${row}")
list(LENGTH cols ncols)
if(NOT ncols EQUAL 15)
  message(FATAL_ERROR "estimates.csv row has ${ncols} fields, expected 15: ${row}")
endif()
expect_match("${fig8}" "2-sigma" "fig8 2-sigma band")
expect_match("${out}" "residuals: P3P check-point error median" "residual statistics")

# ---- bad --init / --region name the option (the global start itself: Localizer.GlobalStart*) --
run(3 localize ${RUN}/log.mcap ${ARGS} --init somewhere -o ${WORK_DIR}/bad)
expect_match("${err}" "--init: expected pose or global, got 'somewhere'" "bad --init")
run(3 localize ${RUN}/log.mcap ${ARGS} --init global --region 1,2,3 -o ${WORK_DIR}/bad)
expect_match("${err}" "--region: expected x0,y0,x1,y1" "bad --region")
run(3 localize ${RUN}/log.mcap ${ARGS} --init global --region 1,2,1,5 -o ${WORK_DIR}/bad)
expect_match("${err}" "--region: the region must have x0 != x1" "empty --region")
run(3 localize ${RUN}/log.mcap ${ARGS} --frame-budget-ms 4 --frame-budget-reserve-ms 4.5
    -o ${WORK_DIR}/bad)
expect_match("${err}" "--frame-budget-reserve-ms: 4.5 must be less than --frame-budget-ms \\(4\\)"
             "reserve not below the budget")

# --blur-refine takes 0 or 1; 0 replays with the detector's blur fit off.
run(2 localize ${RUN}/log.mcap ${ARGS} --blur-refine 2 -o ${WORK_DIR}/bad)
expect_match("${err}" "--blur-refine" "bad --blur-refine named")
run(0 localize ${RUN}/log.mcap ${ARGS} --blur-refine 0 -o ${WORK_DIR}/no_fit)
if(NOT EXISTS ${WORK_DIR}/no_fit/control_points.csv)
  message(FATAL_ERROR "localize --blur-refine 0 wrote no control_points.csv")
endif()

# ---- a truncated log is reported and its readable part replayed -------------------------------
file(SIZE ${RUN}/log.mcap size)
math(EXPR half "${size} * 2 / 3")
execute_process(COMMAND head -c ${half} ${RUN}/log.mcap OUTPUT_FILE ${WORK_DIR}/truncated.mcap)
run(1 localize ${WORK_DIR}/truncated.mcap ${ARGS} --control-points ${RUN}/control_points.csv
    -o ${WORK_DIR}/trunc --mcap ${WORK_DIR}/trunc/result.mcap)
expect_match("${err}" "truncated.mcap" "truncated log reported by name")
expect_match("${out}" "readable part was replayed" "truncated log summary")
if(NOT EXISTS ${WORK_DIR}/trunc/trajectory.tum)
  message(FATAL_ERROR "localize wrote no trajectory for the truncated log")
endif()

# ---- bad inputs: clear error naming the file, exit 3 ------------------------------------------
run(3 localize ${WORK_DIR}/missing.mcap ${ARGS} -o ${WORK_DIR}/x)
expect_match("${err}" "missing.mcap" "missing log named")
file(WRITE ${WORK_DIR}/bad_map.yaml "signs: [{id: 0, x_m: oops}]\n")
run(3 localize ${RUN}/log.mcap --map ${WORK_DIR}/bad_map.yaml --calib ${RUN}/calib.yaml
    --robot ${RUN}/robot.yaml --weights ${WEIGHTS} --no-progress -o ${WORK_DIR}/x)
expect_match("${err}" "bad_map.yaml" "malformed map named")
file(WRITE ${WORK_DIR}/bad_robot.yaml "wheels: {radius_left_m: -1}\n")
run(3 localize ${RUN}/log.mcap --map ${RUN}/map.yaml --calib ${RUN}/calib.yaml
    --robot ${WORK_DIR}/bad_robot.yaml --weights ${WEIGHTS} --no-progress -o ${WORK_DIR}/x)
expect_match("${err}" "bad_robot.yaml" "malformed robot named")
file(WRITE ${WORK_DIR}/bad_calib.yaml "image_width: 640\n")
run(3 localize ${RUN}/log.mcap --map ${RUN}/map.yaml --calib ${WORK_DIR}/bad_calib.yaml
    --robot ${RUN}/robot.yaml --weights ${WEIGHTS} --no-progress -o ${WORK_DIR}/x)
expect_match("${err}" "bad_calib.yaml" "malformed calib named")

# An unwritable --mcap path is named (its parent is a file here).
run(1 localize ${RUN}/log.mcap ${ARGS} -o ${WORK_DIR}/x --mcap ${RUN}/log.mcap/result.mcap)
expect_match("${err}" "log.mcap/result.mcap|log.mcap" "unwritable --mcap named")

# ---- signloc map: the signs from the same log at the true poses --------------------------------
run(0 map ${RUN}/log.mcap --poses ${RUN}/groundtruth.tum --weights ${WEIGHTS}
    --min-detections 3 --compare ${RUN}/map.yaml -o ${WORK_DIR}/mapped.yaml)
message(STATUS "${out}")
if(NOT EXISTS ${WORK_DIR}/mapped.yaml)
  message(FATAL_ERROR "map did not write mapped.yaml")
endif()
# The true signs seen here (two) are mapped, and every true sign with a mapped sign within 1 m is
# within 0.15 m and 3 deg of it (looser than the paper-5 target of 5 cm / 2 deg, which
# scripts/eval-e2e prints; few detections here).
string(REGEX MATCHALL "mapped as sign [0-9]+, error [0-9.]+ m, [0-9.]+ deg" hits "${out}")
string(REGEX MATCHALL "\n  sign [0-9]+:" mapped "${out}")
list(LENGTH mapped n_mapped)
list(LENGTH hits n_hits)
if(n_mapped LESS 2 OR n_hits LESS 2)
  message(FATAL_ERROR "map: expected the two signs in view mapped:\n${out}")
endif()
set(close 0)
foreach(h ${hits})
  string(REGEX REPLACE ".*error ([0-9.]+) m, ([0-9.]+) deg" "\\1;\\2" e "${h}")
  list(GET e 0 e_m)
  list(GET e 1 e_deg)
  if(e_m LESS 0.15 AND e_deg LESS 3)
    math(EXPR close "${close} + 1")
  endif()
endforeach()
if(close LESS n_hits)
  message(FATAL_ERROR "map: ${n_hits} true signs matched, only ${close} within 0.15 m / 3 deg:\n"
                      "${out}")
endif()
run(3 map ${RUN}/log.mcap --poses ${WORK_DIR}/missing.tum -o ${WORK_DIR}/x.yaml)
expect_match("${err}" "missing.tum" "missing poses named")
file(WRITE ${WORK_DIR}/bad.tum "0.0 1.0 oops\n")
run(3 map ${RUN}/log.mcap --poses ${WORK_DIR}/bad.tum -o ${WORK_DIR}/x.yaml)
expect_match("${err}" "bad.tum" "malformed poses named")

# ---- signloc slam: the same log, no poses and no map (docs/slam.md) ------------------------------
# The two signs in view are mapped once each (no duplicate, no phantom) within 0.45 m / 3 deg:
# the route has no loop, so the second sign rests on ~10 m of dead reckoning (seed 3: sigma
# 0.36 m, error 0.37 m; scripts/eval-slam prints the issue's targets on paper-5 and campus-12);
# the map carries each sign's observations and covariance. --compare exits 1 here: three true
# signs are never seen.
run_tool(rc out err slam ${RUN}/log.mcap --calib ${RUN}/calib.yaml --robot ${RUN}/robot.yaml
         --weights ${WEIGHTS} --compare ${RUN}/map.yaml -o ${WORK_DIR}/slam)
message(STATUS "${out}")
if(NOT rc EQUAL 1)
  message(FATAL_ERROR "slam: exit ${rc}, expected 1 (unseen true signs)\n${out}\n${err}")
endif()
foreach(f map.yaml trajectory.tum odometry.tum fig7.svg)
  if(NOT EXISTS ${WORK_DIR}/slam/${f})
    message(FATAL_ERROR "slam did not write ${f}")
  endif()
endforeach()
# The --compare lines of the true signs mapped, and the check that the two in view are mapped
# once each within a bound (offline and --online below).
function(slam_hits text_var hits_var)
  string(REGEX MATCHALL "mapped as sign [0-9]+, error [0-9.]+ m, [0-9.]+ deg" hits "${${text_var}}")
  set(${hits_var} "${hits}" PARENT_SCOPE)
endfunction()
function(expect_two_signs_within label text_var bound_m bound_deg)
  slam_hits(${text_var} hits)
  list(LENGTH hits n_hits)
  if(NOT n_hits EQUAL 2 OR "${${text_var}}" MATCHES "PHANTOM|DUPLICATE")
    message(FATAL_ERROR "${label}: expected the two signs in view mapped once each:\n${${text_var}}")
  endif()
  foreach(h ${hits})
    string(REGEX REPLACE ".*error ([0-9.]+) m, ([0-9.]+) deg" "\\1;\\2" e "${h}")
    list(GET e 0 e_m)
    list(GET e 1 e_deg)
    if(e_m GREATER ${bound_m} OR e_deg GREATER ${bound_deg})
      message(FATAL_ERROR "${label}: ${h} (bound ${bound_m} m / ${bound_deg} deg):\n${${text_var}}")
    endif()
  endforeach()
endfunction()
string(REGEX MATCHALL "\n  sign [0-9]+:" mapped "${out}")
list(LENGTH mapped n_mapped)
if(NOT n_mapped EQUAL 2)
  message(FATAL_ERROR "slam: expected the two signs in view mapped once each:\n${out}")
endif()
expect_two_signs_within("slam" out 0.45 3)
# ---- signloc slam --online: the core's FastSlam, its map smoothed by the keyframe graph ----------
# The same two signs once each; smoothed within 0.10 m / 1 deg (seed 3: 0.005 and 0.033 m; the
# filter's own map, --no-smooth: 0.058 and 0.134 m, so the bound fails without the smoother).
run_tool(rc out err slam ${RUN}/log.mcap --calib ${RUN}/calib.yaml --robot ${RUN}/robot.yaml
         --weights ${WEIGHTS} --compare ${RUN}/map.yaml --online -o ${WORK_DIR}/slam-online)
if(NOT rc EQUAL 1 OR NOT out MATCHES "smoothed: [0-9]+ keyframes, [0-9]+ detections \\([0-9]+ associated")
  message(FATAL_ERROR "slam --online: exit ${rc} (expected 1) or no smoothing line:\n${out}\n${err}")
endif()
expect_two_signs_within("slam --online" out 0.10 1)
run_tool(rc out err slam ${RUN}/log.mcap --calib ${RUN}/calib.yaml --robot ${RUN}/robot.yaml
         --weights ${WEIGHTS} --compare ${RUN}/map.yaml --online --no-smooth
         -o ${WORK_DIR}/slam-online-raw)
slam_hits(out hits)
list(LENGTH hits n_hits)
if(NOT rc EQUAL 1 OR out MATCHES "smoothed:" OR NOT n_hits EQUAL 2)
  message(FATAL_ERROR "slam --online --no-smooth: exit ${rc}, expected the filter's map:\n${out}")
endif()

file(READ ${WORK_DIR}/slam/map.yaml slam_map)
expect_match("${slam_map}" "observations: [0-9]+" "slam map observations")
expect_match("${slam_map}" "covariance: \\[" "slam map covariance")
run(3 slam ${WORK_DIR}/missing.mcap --robot ${RUN}/robot.yaml --calib ${RUN}/calib.yaml
    -o ${WORK_DIR}/slam_x)
expect_match("${err}" "missing.mcap" "slam: missing log named")
file(WRITE ${WORK_DIR}/bad_robot.yaml "wheels: {radius_left_m: .nan}\n")
run(3 slam ${RUN}/log.mcap --robot ${WORK_DIR}/bad_robot.yaml --calib ${RUN}/calib.yaml
    -o ${WORK_DIR}/slam_x)
expect_match("${err}" "bad_robot.yaml" "slam: malformed robot named")
run(3 slam ${RUN}/log.mcap --robot ${RUN}/robot.yaml --calib ${WORK_DIR}/missing_calib.yaml
    -o ${WORK_DIR}/slam_x)
expect_match("${err}" "missing_calib.yaml" "slam: missing calib named")

# ---- kidnap recovery (augmented MCL, localize's default) -----------------------------------------
# tiny-kidnapped: carried 2.8 m after C. With the defaults the filter re-localises (the kidnap line
# names the detection, not -1) and is back under 0.5 m at D; with injection off it stays lost
# there (> 1 m), so the check can fail.
set(KID ${WORK_DIR}/kid)
run(0 simulate ${SOURCE_DIR}/tests/data/localize/tiny-kidnapped.yaml --renderer sign --seed 3 -q
    -o ${KID})
set(KARGS --map ${KID}/map.yaml --calib ${KID}/calib.yaml --robot ${KID}/robot.yaml
          --weights ${WEIGHTS} --no-progress)
function(error_at_d csv result)
  file(STRINGS ${csv} rows REGEX "^D,")
  string(REPLACE "," ";" cols "${rows}")
  list(GET cols 2 e)
  set(${result} ${e} PARENT_SCOPE)
endfunction()
run(0 localize ${KID}/log.mcap ${KARGS} -o ${WORK_DIR}/kid-out)
expect_match("${out}" "kidnap at t=[0-9.]+ s .*error < 0.4 m after [1-9][0-9]* sign detection"
             "kidnap recovered")
error_at_d(${WORK_DIR}/kid-out/control_points.csv e_d)
if(e_d GREATER 0.5)
  message(FATAL_ERROR "kidnapped: filter error at D ${e_d} m > 0.5 m (recovery expected)")
endif()
run(0 localize ${KID}/log.mcap ${KARGS} --alpha-slow 0 -o ${WORK_DIR}/kid-off)
expect_match("${out}" "after -1 sign detection" "without injection the kidnap is not recovered")
error_at_d(${WORK_DIR}/kid-off/control_points.csv e_off)
if(NOT e_off GREATER 1.0)
  message(FATAL_ERROR "kidnapped without injection: error at D ${e_off} m <= 1 m (expected lost)")
endif()
