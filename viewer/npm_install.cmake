# Installs the web viewer's npm packages (viewer/package.json, pinned by package-lock.json)
# into DST/node_modules; run by the build as `cmake -DSRC=<repo>/viewer -DDST=<build>/viewer
# -DNPM=<npm or empty> -P npm_install.cmake`.
#
# Never fails the build: without npm or without network it prints one warning, and then
# `anatex view` reports that niivue is missing and the viewer test skips. Quick when the
# install is current (the lock file copy in DST equals the source one and niivue is there).
set(lock_src ${SRC}/package-lock.json)
set(lock_dst ${DST}/package-lock.json)
set(module ${DST}/node_modules/@niivue/niivue/dist/index.js)
if(EXISTS ${module} AND EXISTS ${lock_dst})
  file(SHA256 ${lock_src} h_src)
  file(SHA256 ${lock_dst} h_dst)
  if(h_src STREQUAL h_dst)
    return()
  endif()
endif()
if(NOT NPM)
  message(WARNING "anatex viewer: npm not found; `anatex view` and its test need @niivue/niivue "
                  "(install nodejs and npm, e.g. scripts/install-deps.sh, and rebuild)")
  return()
endif()
file(MAKE_DIRECTORY ${DST})
file(COPY ${SRC}/package.json ${lock_src} DESTINATION ${DST})
message(STATUS "anatex viewer: npm ci in ${DST}")
execute_process(
  COMMAND ${NPM} ci --ignore-scripts --no-audit --no-fund --loglevel=error
          --fetch-retries=1 --fetch-retry-mintimeout=2000 --fetch-retry-maxtimeout=10000 --fetch-timeout=60000
  WORKING_DIRECTORY ${DST}
  RESULT_VARIABLE rc
  OUTPUT_VARIABLE out
  ERROR_VARIABLE err
  TIMEOUT 300)
if(NOT rc EQUAL 0 OR NOT EXISTS ${module})
  string(REGEX REPLACE "\n.*" "" first_line "${err}")
  message(WARNING "anatex viewer: `npm ci` failed in ${DST} (${rc}: ${first_line}); `anatex view` will "
                  "report niivue missing and its test will skip. Rebuild with network access to retry.")
  file(REMOVE ${lock_dst})  # not current: the next build tries again
endif()
