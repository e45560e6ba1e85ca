# Checks the PSNR the report's Problem 1 table gives a picture against the course's reference:
# cmake -DREPORT=report.md -DPICTURE=render_nerf.gif -DMIN_PSNR=18 -P check_psnr.cmake
cmake_policy(SET CMP0007 NEW)  # keep the empty cell before the first "|"
file(STRINGS ${REPORT} rows REGEX "^\\| ${PICTURE} \\|")
if(NOT rows)
  message(FATAL_ERROR "${REPORT} has no row for ${PICTURE} in its comparison with the course's pictures")
endif()
list(GET rows 0 row)
string(REPLACE "|" ";" cells "${row}")
list(GET cells 5 psnr)
string(STRIP "${psnr}" psnr)
if(NOT psnr MATCHES "^[0-9.]+$" OR psnr LESS MIN_PSNR)
  message(FATAL_ERROR "${PICTURE}: PSNR against the course's picture is '${psnr}' dB; expected >= ${MIN_PSNR} dB")
endif()
message(STATUS "${PICTURE}: ${psnr} dB against the course's picture (>= ${MIN_PSNR})")
