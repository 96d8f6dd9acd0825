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
