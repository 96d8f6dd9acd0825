# The flowput command line: usage errors and bad input files reach the user as a message naming
# the flag or the file, with exit status 2 (usage) or 1 (input), never a crash.
if(NOT TARGET flowput)
  return()
endif()
function(flowput_cli_test name status match)
  add_test(NAME cli_${name}
    COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:flowput>;${ARGN}" -DSTATUS=${status} "-DMATCH=${match}"
            -P ${CMAKE_CURRENT_SOURCE_DIR}/expect.cmake)
  set_tests_properties(cli_${name} PROPERTIES LABELS cli TIMEOUT 90)
endfunction()

flowput_cli_test(help 0 "track DIR" --help)
flowput_cli_test(unknown_command 2 "unknown command 'frobnicate'" frobnicate)
# A flag given last, without its value, is named in the message (cli::flag_value).
flowput_cli_test(track_flag_without_value 2 "flowput track: --out needs a value" track --out)
flowput_cli_test(layout_flag_without_value 2 "flowput layout: --cell needs a value" layout --cell)
flowput_cli_test(bad_integer 2 "--frame expects an integer, got 'x'" layout --frame x)
flowput_cli_test(bad_number_list 2 "--area expects 4 comma-separated numbers" layout --area 1,2)
flowput_cli_test(unexpected_argument 2 "unexpected argument --nope" projectability --nope)
# A scene directory that does not exist: an input error naming it.
flowput_cli_test(missing_scene 1 "no-such-scene" track ${CMAKE_CURRENT_BINARY_DIR}/no-such-scene --model box=${PROJECT_SOURCE_DIR}/no-such-model.ply)
# recognize --up without NAME=: the message lists every form, 'search' (unknown up) included.
flowput_cli_test(recognize_up_without_name 2 "--up expects NAME=X,Y,Z, NAME=scene, NAME=rest or NAME=search" recognize --up milk)
# eval track: two positional arguments, --model as for track; a wrong count names the usage.
flowput_cli_test(eval_track_usage 2 "usage: flowput eval track DIR poses.jsonl \\[--model" eval track only-one-argument)
flowput_cli_test(eval_track_unknown_option 2 "unknown option --symmetry" eval track a b --symmetry)

# --- The set-up on the virtual hardware (docs/SETUP.md): record, calibrate live, doctor ---------
# Each step of docs/SETUP.md is one of these commands. They share a folder that the first test
# empties (a fixture), so that a second ctest run starts from nothing.
set(setup_dir ${CMAKE_CURRENT_BINARY_DIR}/setup)
# The live runs take a minute or more on a loaded machine: 280 s for the command.
function(flowput_setup_test name status match)
  add_test(NAME cli_${name}
    COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:flowput>;${ARGN}" -DSTATUS=${status} "-DMATCH=${match}" -DTIMEOUT=280
            -P ${CMAKE_CURRENT_SOURCE_DIR}/expect.cmake)
  set_tests_properties(cli_${name} PROPERTIES LABELS cli TIMEOUT 300 FIXTURES_REQUIRED setup_dir)
endfunction()
# The same with a command line that is not flowput's own (a shell with a limit, an environment).
function(flowput_setup_raw_test name status match)
  add_test(NAME cli_${name}
    COMMAND ${CMAKE_COMMAND} "-DCMD=${ARGN}" -DSTATUS=${status} "-DMATCH=${match}" -DTIMEOUT=280 -P ${CMAKE_CURRENT_SOURCE_DIR}/expect.cmake)
  set_tests_properties(cli_${name} PROPERTIES LABELS cli TIMEOUT 300 FIXTURES_REQUIRED setup_dir)
endfunction()
add_test(NAME cli_setup_clean COMMAND ${CMAKE_COMMAND} -E rm -rf ${setup_dir})
set_tests_properties(cli_setup_clean PROPERTIES FIXTURES_SETUP setup_dir LABELS cli)

# record: any source into a BOP scene that replays; a camera lost mid-run keeps what came before;
# a write that fails (a file-size limit stands in for a full disk) is a clear error and no scene
# is left as if complete.
flowput_setup_test(record_sim 0 "recorded 20 frames" record sim:toy_car --out ${setup_dir}/rec --frames 20 --no-pacing)
flowput_setup_test(record_replays 0 "recorded 20 frames" record replay:${setup_dir}/rec --out ${setup_dir}/rec_copy --no-pacing)
# The recording is a fixture: a test that reads it runs it first, also when run alone (ctest -R).
set_tests_properties(cli_record_sim PROPERTIES FIXTURES_SETUP recording)
set_tests_properties(cli_record_replays PROPERTIES FIXTURES_REQUIRED "setup_dir;recording")
flowput_setup_test(record_camera_lost 1 "recorded 12 frames.*the camera was lost: .*no frame 12"
                   record sim:toy_car --out ${setup_dir}/rec_lost --frames 40 --fault lost:12-30 --no-pacing)
flowput_setup_test(record_lost_keeps_frames 0 "recorded 12 frames" record replay:${setup_dir}/rec_lost --out ${setup_dir}/rec_lost_copy --no-pacing)
set_tests_properties(cli_record_camera_lost PROPERTIES FIXTURES_SETUP record_camera_lost)
set_tests_properties(cli_record_lost_keeps_frames PROPERTIES FIXTURES_REQUIRED "setup_dir;record_camera_lost")
flowput_setup_raw_test(record_full_disk 1 "writing frame 0 failed: .*write"
                       sh -c "ulimit -f 64 && exec $<TARGET_FILE:flowput> record sim:toy_car --out ${setup_dir}/rec_full --frames 5 --no-pacing")
flowput_setup_test(record_full_disk_not_complete 1 "${setup_dir}/rec_full"
                   record replay:${setup_dir}/rec_full --out ${setup_dir}/rec_full_copy --no-pacing)
set_tests_properties(cli_record_full_disk PROPERTIES FIXTURES_SETUP record_full_disk)
set_tests_properties(cli_record_full_disk_not_complete PROPERTIES FIXTURES_REQUIRED "setup_dir;record_full_disk")
# Frames whose colour and IR did not come (a live camera's dropped partner frames) are left out
# with a message naming why (stderr, after the summary on stdout), the run goes on (a gap), and
# the recording replays whole.
flowput_setup_test(record_unpaired_frames 0 "recorded 20 frames \\(.*1 gap.*left out a frame at 0.167 s: .*rgb and ir must be present"
                   record sim:toy_car --out ${setup_dir}/rec_unpaired --frames 20 --fault unpaired:5-6 --no-pacing)
flowput_setup_test(record_unpaired_replays 0 "recorded 20 frames" record replay:${setup_dir}/rec_unpaired --out ${setup_dir}/rec_unpaired_copy --no-pacing)
set_tests_properties(cli_record_unpaired_frames PROPERTIES FIXTURES_SETUP record_unpaired)
set_tests_properties(cli_record_unpaired_replays PROPERTIES FIXTURES_REQUIRED "setup_dir;record_unpaired")

# calibrate, live, on the virtual hardware (latency with jitter, dropped frames, auto-exposure,
# warm-up): against the simulator's projector (the printed truth line), kept views replay.
flowput_setup_test(calibrate_live 0 "against the truth: pose [0-1]\\.[0-9]+ mm.*wrote .*calib\\.yaml.*calib_empty_table.*wrote .*calib_table_model\\.bin"
                   calibrate --source sim:calib_boxes --projector sim --views 2 --yes --out ${setup_dir}/calib.yaml --record ${setup_dir}/views)
set_tests_properties(cli_calibrate_live PROPERTIES FIXTURES_SETUP calib)
flowput_setup_test(calibrate_recorded_view 0 "wrote .*calib_replay\\.yaml"
                   calibrate --source replay:${setup_dir}/views/view_0 --out ${setup_dir}/calib_replay.yaml)
set_tests_properties(cli_calibrate_recorded_view PROPERTIES FIXTURES_REQUIRED "setup_dir;calib")
flowput_setup_test(calibrate_camera_lost 1 "recorded view 1 to .*views_lost/view_0.*the camera was lost.*1 complete view\\(s\\) were captured and are kept"
                   calibrate --source sim:calib_boxes --projector sim --views 2 --yes --out ${setup_dir}/calib_lost.yaml
                   --rig latency_min=2 --rig latency_max=2 --rig drop=0 --rig mixed=0 --fault lost:170-100000 --record ${setup_dir}/views_lost)
# What was captured before the camera went is a view that calibrates again without the camera.
flowput_setup_test(calibrate_lost_view_kept 0 "calibration from 1 view\\(s\\).*wrote .*calib_lost_replay\\.yaml"
                   calibrate --source replay:${setup_dir}/views_lost/view_0 --out ${setup_dir}/calib_lost_replay.yaml)
set_tests_properties(cli_calibrate_camera_lost PROPERTIES FIXTURES_SETUP calibrate_camera_lost)
set_tests_properties(cli_calibrate_lost_view_kept PROPERTIES FIXTURES_REQUIRED "setup_dir;calibrate_camera_lost")
flowput_setup_raw_test(calibrate_window_without_display 1 "--projector window:HDMI-9: .*DISPLAY"
                   ${CMAKE_COMMAND} -E env --unset=DISPLAY --unset=WAYLAND_DISPLAY $<TARGET_FILE:flowput>
                   calibrate --source replay:${setup_dir}/rec --projector window:HDMI-9 --yes)
set_tests_properties(cli_calibrate_window_without_display PROPERTIES FIXTURES_REQUIRED "setup_dir;recording")
# A display without the named monitor (a virtual X server of one 1280x800 screen): the error
# lists the monitors there are, with their resolutions.
find_program(FLOWPUT_XVFB_RUN xvfb-run)
if(FLOWPUT_XVFB_RUN)
  flowput_setup_raw_test(calibrate_window_lists_monitors 1 "--projector window:HDMI-9: no monitor 'HDMI-9': the display has 1 monitor\\(s\\): 0: '[^']+' 1280x800"
                         ${FLOWPUT_XVFB_RUN} -a -s "-screen 0 1280x800x24 -nolisten tcp" $<TARGET_FILE:flowput>
                         calibrate --source replay:${setup_dir}/rec --projector window:HDMI-9 --yes)
  set_tests_properties(cli_calibrate_window_lists_monitors PROPERTIES FIXTURES_REQUIRED "setup_dir;recording")
endif()

# doctor as in step 3 of docs/SETUP.md, before any calibration: every check of the camera passes.
flowput_setup_test(setup_doctor 0 "PASS camera: .*PASS depth: .*PASS table: .*SKIP display: .*OK: 0 failure\\(s\\), 0 warning"
                   doctor --source sim:calib_boxes)
# doctor: the good set-up passes; each fault is named with its fix.
function(flowput_doctor_test name status match)
  flowput_setup_test(doctor_${name} ${status} "${match}" doctor --source sim:calib_boxes --calibration ${setup_dir}/calib.yaml ${ARGN})
  set_tests_properties(cli_doctor_${name} PROPERTIES FIXTURES_REQUIRED "setup_dir;calib")
endfunction()
flowput_doctor_test(ok 0 "PASS calibration: .*still holds.*OK: 0 failure")
flowput_doctor_test(wrong_display 2 "FAIL display: +no display 'HDMI-9'.*the displays there are: sim 1280x800" --display HDMI-9)
flowput_doctor_test(moved_projector 2 "FAIL calibration: +PROJECTOR_MOVED" --set projector.position=[0.01,-0.1,2.35])
flowput_doctor_test(covered_camera 2 "FAIL depth: .*lens covered" --fault covered:0-100000)
# The camera turned up, away from the table (the floor would be a plane too).
flowput_doctor_test(no_table 2 "FAIL table: +no table in view" "--set" "camera={look_at: [0, 5, 3.0]}")
# A bright projector and a camera in manual exposure (auto-exposure would dim it).
flowput_doctor_test(washed_out 2 "FAIL patterns: .*93 % of the lit pixels saturate.*washed out" --set projector.brightness=2.0 --rig auto_exposure=0)
flowput_doctor_test(other_resolution 2 "FAIL display: .*1920x1080 but the calibration is for a projector of 1280x800"
                    --set projector.width=1920 --set projector.height=1080)
# A calibration file of another camera: refused naming both resolutions.
add_test(NAME cli_setup_other_camera_file
         COMMAND ${CMAKE_COMMAND} -DIN=${setup_dir}/calib.yaml -DOUT=${setup_dir}/calib_640.yaml "-DFROM=width: 512" "-DTO=width: 640"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/replace_in_file.cmake)
set_tests_properties(cli_setup_other_camera_file PROPERTIES FIXTURES_REQUIRED "setup_dir;calib" FIXTURES_SETUP calib640 LABELS cli)
flowput_setup_test(doctor_other_camera 2 "calib_640\\.yaml is for a camera of 640x424, the source delivers 512x424"
                   doctor --source sim:calib_boxes --calibration ${setup_dir}/calib_640.yaml)
set_tests_properties(cli_doctor_other_camera PROPERTIES FIXTURES_REQUIRED "setup_dir;calib640")
# calibrate --check with a calibration of another camera: refused naming both resolutions.
flowput_setup_test(calibrate_check_other_camera 1 "calib_640\\.yaml: the calibration is for a camera of 640x424, sim:calib_boxes delivers 512x424"
                   calibrate --check ${setup_dir}/calib_640.yaml --source sim:calib_boxes)
set_tests_properties(cli_calibrate_check_other_camera PROPERTIES FIXTURES_REQUIRED "setup_dir;calib640")
# The table model of the live calibration, given with a calibration of another camera: refused
# naming both resolutions, before anything is served.
# (A replay: its camera is known only from its frames, so the table model is checked against the
# calibration's; a sim: source's calibration is checked first, below.)
flowput_setup_test(serve_table_model_other_camera 1 "calib_table_model\\.bin: made for a 512.+424 camera, this camera is 640.+424"
                   serve --source replay:${setup_dir}/rec --calibration ${setup_dir}/calib_640.yaml --table-model ${setup_dir}/calib_table_model.bin
                   --listen 127.0.0.1:0)
set_tests_properties(cli_serve_table_model_other_camera PROPERTIES FIXTURES_REQUIRED "setup_dir;calib640;recording")
# serve refuses a projector calibration made for another camera than a sim: source's, naming both.
flowput_setup_test(serve_other_camera 1 "calib_640\\.yaml: is for a 640x424 camera, the frames are 512x424 \\(sim:relief_map\\)"
                   serve --source sim:relief_map --calibration ${setup_dir}/calib_640.yaml --listen 127.0.0.1:0)
set_tests_properties(cli_serve_other_camera PROPERTIES FIXTURES_REQUIRED "setup_dir;calib640")

# The last steps of docs/SETUP.md: the models, and serving with the live calibration (stopped by
# SIGINT once two seconds of projector frames are drawn; serve shuts down cleanly, exit status 0).
flowput_setup_test(setup_models 0 "" models --out ${setup_dir}/models)
set_tests_properties(cli_setup_models PROPERTIES FIXTURES_SETUP models)
flowput_setup_raw_test(setup_serve 0 "table model .*calib_table_model\\.bin loaded.*projector 1280x800 to .*frames.*SIGINT, shutting down"
                       sh ${CMAKE_CURRENT_SOURCE_DIR}/interrupt_when.sh ${setup_dir}/frames/frame_000060.png
                       $<TARGET_FILE:flowput> serve --source sim:relief_map
                       --calibration ${setup_dir}/calib.yaml --table-model ${setup_dir}/calib_table_model.bin --render ${setup_dir}/frames --listen 127.0.0.1:0
                       --model relief=${setup_dir}/models/relief_map.ply --regions relief=${PROJECT_SOURCE_DIR}/scenarios/regions/relief_map.regions.json)
set_tests_properties(cli_setup_serve PROPERTIES FIXTURES_REQUIRED "setup_dir;calib;models")
# The two apps of step 7, each against the serve of step 7 (setup_app.sh), with the Python of
# Debian's python3-grpcio (the server's FLOWPUT_PYTHON_OK: the generated client in build/python).
if(FLOWPUT_PYTHON_OK)
  foreach(app_model photo_browser:relief_map:relief car_configurator:toy_car:car)
    string(REPLACE ":" ";" am ${app_model})
    list(GET am 0 app)
    list(GET am 1 model)
    list(GET am 2 name)
    flowput_setup_raw_test(setup_app_${app} 0 "registered model [0-9]+ '${name}' with"
                           sh ${CMAKE_CURRENT_SOURCE_DIR}/setup_app.sh $<TARGET_FILE:flowput> ${FLOWPUT_PYTHON3} ${CMAKE_BINARY_DIR}/python
                           ${PROJECT_SOURCE_DIR} ${setup_dir} ${model} ${app} ${model} ${name})
    set_tests_properties(cli_setup_app_${app} PROPERTIES FIXTURES_REQUIRED "setup_dir;calib;models")
  endforeach()
endif()

# Ctrl-C during a recording (SIGINT once the third frame is on disk, real-time pacing): the run
# stops, the frames so far are a complete scene that replays.
flowput_setup_raw_test(record_ctrl_c 0 "stopped by signal 2: recorded ([3-9]|[1-9][0-9]+) frames"
                       sh ${CMAKE_CURRENT_SOURCE_DIR}/interrupt_when.sh ${setup_dir}/rec_ctrl_c/depth/000002.png
                       $<TARGET_FILE:flowput> record sim:toy_car --out ${setup_dir}/rec_ctrl_c --seconds 100)
flowput_setup_test(record_ctrl_c_replays 0 "recorded [1-9][0-9]* frames" record replay:${setup_dir}/rec_ctrl_c --out ${setup_dir}/rec_ctrl_c_copy --no-pacing)
set_tests_properties(cli_record_ctrl_c PROPERTIES FIXTURES_SETUP record_ctrl_c)
set_tests_properties(cli_record_ctrl_c_replays PROPERTIES FIXTURES_REQUIRED "setup_dir;record_ctrl_c")

# flowput touches --regions: a scene of §8.3's touch targets (the relief's peak among them), its
# touches named by the relief's region file, scored against the scene's ground truth names; a file
# naming a triangle the model lacks is refused naming the file, key and reason; an unknown model
# name lists the scene's models.
flowput_setup_test(touches_scene 0 "wrote 150 frames" sim touch_targets --out ${setup_dir}/touch_targets --frames 150)
set_tests_properties(cli_touches_scene PROPERTIES FIXTURES_SETUP touch_scene)
flowput_setup_test(touches_regions 0 "touches: 150 frames, [1-9][0-9]* touches, wrote"
                   touches ${setup_dir}/touch_targets --regions relief=${PROJECT_SOURCE_DIR}/scenarios/regions/relief_map.regions.json
                   --out ${setup_dir}/touch_targets.jsonl)
set_tests_properties(cli_touches_regions PROPERTIES FIXTURES_REQUIRED "setup_dir;touch_scene" FIXTURES_SETUP touch_events)
flowput_setup_test(touches_regions_named 0 "regions: [1-9][0-9]* of [1-9][0-9]* detected touches in or naming a region named right \\(100 %\\)"
                   eval touch ${setup_dir}/touch_targets ${setup_dir}/touch_targets.jsonl)
set_tests_properties(cli_touches_regions_named PROPERTIES FIXTURES_REQUIRED "setup_dir;touch_scene;touch_events")
flowput_setup_test(touches_bad_regions 1 "bad_triangle\\.regions\\.json: regions\\[0\\]\\.triangles\\[0\\]: triangle 999999 does not exist"
                   touches ${setup_dir}/touch_targets --regions relief=${CMAKE_CURRENT_SOURCE_DIR}/bad_triangle.regions.json)
set_tests_properties(cli_touches_bad_regions PROPERTIES FIXTURES_REQUIRED "setup_dir;touch_scene")
flowput_setup_test(touches_regions_unknown_model 2 "--regions car=\\.\\.\\.: no model of that name \\(the models: block, relief"
                   touches ${setup_dir}/touch_targets --regions car=${PROJECT_SOURCE_DIR}/scenarios/regions/toy_car.regions.json)
set_tests_properties(cli_touches_regions_unknown_model PROPERTIES FIXTURES_REQUIRED "setup_dir;touch_scene")
