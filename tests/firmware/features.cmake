# `signloc features`: writes Lowe's .key format for good images; a clear message and exit code 3
# (kExitBadInput) for missing, empty, non-image, corrupt, truncated, zero-size and huge files;
# the SIFT parameter options change the keypoints and reject out-of-range values.
# Run by ctest as tool_features with -DSIGNLOC -DEMULATOR -DSOURCE_DIR -DWORK_DIR.
file(REMOVE_RECURSE ${WORK_DIR})
file(MAKE_DIRECTORY ${WORK_DIR})
set(DATA ${SOURCE_DIR}/tests/data/features)

include(${SOURCE_DIR}/tests/support/tool_test.cmake)

# The message must name the file and the problem.
function(expect_bad_input file fragment)
  expect_rejected("features ${file}" "${file};${fragment}" features ${file})
endfunction()

# Good input: PNG (colour) and the same scene as PGM (gray, BT.601) give the same keypoints.
run_tool(rc so se features ${DATA}/scene_160x120.png -o ${WORK_DIR}/png.key)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "features png failed (${rc}): ${so} ${se}")
endif()
run_tool(rc so se features ${DATA}/scene_160x120.pgm -o ${WORK_DIR}/pgm.key --repeat 3)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "features pgm --repeat 3 failed (${rc}): ${so} ${se}")
endif()
file(READ ${WORK_DIR}/png.key png_key)
file(READ ${WORK_DIR}/pgm.key pgm_key)
if(NOT png_key STREQUAL pgm_key)
  message(FATAL_ERROR "PNG and PGM of the same scene gave different keypoints")
endif()
file(STRINGS ${WORK_DIR}/png.key lines)
list(GET lines 0 header)
if(NOT header MATCHES "^([0-9]+) 128$")
  message(FATAL_ERROR "bad .key header '${header}'")
endif()
set(count ${CMAKE_MATCH_1})
if(count LESS 10)
  message(FATAL_ERROR "only ${count} keypoints in the test scene")
endif()
# Per keypoint: one line of row col scale orientation, then 128 integers on 7 lines.
list(LENGTH lines n_lines)
math(EXPR expected "1 + ${count} * 8")
if(NOT n_lines EQUAL expected)
  message(FATAL_ERROR ".key has ${n_lines} lines, expected ${expected}")
endif()
list(GET lines 1 first)
if(NOT first MATCHES "^[0-9]+\\.[0-9]+ [0-9]+\\.[0-9]+ [0-9]+\\.[0-9]+ -?[0-9]+\\.[0-9]+$")
  message(FATAL_ERROR "bad keypoint line '${first}'")
endif()
list(GET lines 2 desc)
string(REGEX MATCHALL "[0-9]+" values "${desc}")
list(LENGTH values n_values)
if(NOT n_values EQUAL 20)
  message(FATAL_ERROR "descriptor line has ${n_values} values: '${desc}'")
endif()
message(STATUS "ok: ${count} keypoints, PNG == PGM, --repeat 3 == single run")

# SIFT parameter options: each changes the keypoints the way its SiftParams field should.
function(key_count out)
  run_tool(rc so se features ${DATA}/scene_160x120.pgm -o ${WORK_DIR}/opt.key ${ARGN})
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "features ${ARGN} failed (${rc}): ${so} ${se}")
  endif()
  file(STRINGS ${WORK_DIR}/opt.key first LIMIT_COUNT 1)
  string(REGEX MATCH "^[0-9]+" n "${first}")
  set(${out} ${n} PARENT_SCOPE)
endfunction()
key_count(n_no_extra --extra-layers 0)
key_count(n_up --upsample)
key_count(n_dark --polarity 1)
key_count(n_strict --contrast-threshold 0.08)
if(NOT n_no_extra LESS count OR NOT n_up GREATER count OR NOT n_dark LESS count OR
   NOT n_strict LESS count)
  message(FATAL_ERROR "keypoints: default ${count}, --extra-layers 0 ${n_no_extra}, --upsample "
                      "${n_up}, --polarity 1 ${n_dark}, --contrast-threshold 0.08 ${n_strict}")
endif()
message(STATUS "ok: default ${count}, no extra layer ${n_no_extra}, upsampled ${n_up}, dark "
               "only ${n_dark}, stricter contrast ${n_strict}")
# The detector's parameters (--detector-params) equal their options spelled out.
run_tool(rc so se features ${DATA}/scene_160x120.pgm -o ${WORK_DIR}/preset.key --detector-params)
run_tool(rc2 so2 se2 features ${DATA}/scene_160x120.pgm -o ${WORK_DIR}/spelled.key
         --extra-layers 2 --contrast-threshold 0.04 --decimation every-second
         --descriptor-samples 3 --orientation-radius 3)
file(READ ${WORK_DIR}/preset.key preset_key)
file(READ ${WORK_DIR}/spelled.key spelled_key)
if(NOT rc EQUAL 0 OR NOT rc2 EQUAL 0 OR NOT preset_key STREQUAL spelled_key)
  message(FATAL_ERROR "--detector-params (${rc}: ${se}) differs from its options spelled out "
                      "(${rc2}: ${se2})")
endif()
key_count(n_every_second --decimation every-second)
if(n_every_second EQUAL 0)
  message(FATAL_ERROR "--decimation every-second found no keypoints")
endif()
run_tool(rc so se features ${DATA}/scene_160x120.pgm --detector-params --extra-layers 1)
if(rc EQUAL 0)
  message(FATAL_ERROR "--detector-params with --extra-layers was accepted")
endif()
expect_rejected("--decimation sideways" "decimation;sideways"
                features ${DATA}/scene_160x120.pgm --decimation sideways)
expect_rejected("--descriptor-samples 4" "descriptor_samples_per_cell"
                features ${DATA}/scene_160x120.pgm --descriptor-samples 4)
expect_rejected("--orientation-radius 9" "orientation_radius_sigmas"
                features ${DATA}/scene_160x120.pgm --orientation-radius 9)
expect_rejected("--contrast-threshold 2" "contrast_threshold"
                features ${DATA}/scene_160x120.pgm --contrast-threshold 2)
expect_rejected("--extra-layers 3" "first_octave_extra_layers"
                features ${DATA}/scene_160x120.pgm --extra-layers 3)
expect_rejected("--edge-threshold nan" "edge_threshold"
                features ${DATA}/scene_160x120.pgm --edge-threshold nan)
# A 400x300 image doubled is larger than the build's maximum frame: refused, not overflowed.
execute_process(COMMAND sh -c "printf 'P5\\n400 300\\n255\\n'; head -c 120000 /dev/zero"
                OUTPUT_FILE ${WORK_DIR}/big.pgm)
expect_rejected("--upsample 400x300" "big.pgm;maximum size"
                features ${WORK_DIR}/big.pgm --upsample)

# Bad input.
expect_bad_input(${WORK_DIR}/missing.png "cannot open")
file(WRITE ${WORK_DIR}/empty.jpg "")
expect_bad_input(${WORK_DIR}/empty.jpg "empty")
file(WRITE ${WORK_DIR}/notes.png "just some text, not an image\n")
expect_bad_input(${WORK_DIR}/notes.png "not an image")
execute_process(COMMAND head -c 700 ${DATA}/scene_160x120.png OUTPUT_FILE ${WORK_DIR}/cut.png)
expect_bad_input(${WORK_DIR}/cut.png "truncated")
execute_process(COMMAND head -c 9000 ${DATA}/scene_160x120.pgm OUTPUT_FILE ${WORK_DIR}/cut.pgm)
expect_bad_input(${WORK_DIR}/cut.pgm "truncated")
# The real PNG signature and header, then garbage instead of the image data.
execute_process(COMMAND sh -c "head -c 33 '${DATA}/scene_160x120.png'; printf 'garbage%.0s' 1 2 3 4 5 6 7 8 9"
                OUTPUT_FILE ${WORK_DIR}/corrupt.png)
expect_bad_input(${WORK_DIR}/corrupt.png "corrupt")
file(WRITE ${WORK_DIR}/zero.pgm "P5\n0 0\n255\n")
expect_bad_input(${WORK_DIR}/zero.pgm "${WORK_DIR}/zero.pgm")
file(WRITE ${WORK_DIR}/huge.pgm "P5\n100000 80000\n255\nxx")
expect_bad_input(${WORK_DIR}/huge.pgm "larger than")
file(WRITE ${WORK_DIR}/tiny.pgm "P5\n4 4\n255\n0123456789abcdef")
expect_bad_input(${WORK_DIR}/tiny.pgm "smaller than")

# Unwritable output: the command ran but failed (exit 1), naming the file.
run_tool(rc so se features ${DATA}/scene_160x120.pgm -o /nonexistent-dir/out.key)
if(NOT rc EQUAL 1 OR NOT se MATCHES "/nonexistent-dir/out.key")
  message(FATAL_ERROR "unwritable -o: exit ${rc}, stderr '${se}'")
endif()
# Usage errors: CLI11's own non-zero exit codes (not a crash: no signal).
foreach(args "features" "features;${DATA}/scene_160x120.pgm;--repeat;0")
  run_tool(rc so se ${args})
  if(NOT rc MATCHES "^[0-9]+$" OR rc EQUAL 0 OR rc GREATER 127)
    message(FATAL_ERROR "'${args}': exit '${rc}', expected a usage error")
  endif()
endforeach()
