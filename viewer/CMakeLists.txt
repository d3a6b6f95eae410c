# The 4D viewer: `footscan view` serves the page bundled here (docs/viewer.md).
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
footscan_add_library(NAME viewer DEPS footscan::sim PRIVATE_DEPS PkgConfig::HTTPLIB
                     TEST_DEPS PkgConfig::HTTPLIB)

# The page: viewer/web/src bundled with three.js by esbuild into build/<tree>/viewer/page
# (index.html, app.js). The npm packages are installed by the setup step (`npm ci --prefix
# viewer/web`, pinned by package-lock.json), never by the build: without them it fails saying so.
include(GNUInstallDirs)
set(FOOTSCAN_VIEWER_WEB_DIR ${CMAKE_CURRENT_SOURCE_DIR}/web)
set(FOOTSCAN_VIEWER_PAGE_DIR ${CMAKE_CURRENT_BINARY_DIR}/page)
file(GLOB_RECURSE viewer_web_sources CONFIGURE_DEPENDS ${FOOTSCAN_VIEWER_WEB_DIR}/src/*.js)
add_custom_command(
  OUTPUT ${FOOTSCAN_VIEWER_PAGE_DIR}/app.js ${FOOTSCAN_VIEWER_PAGE_DIR}/index.html
  COMMAND ${CMAKE_COMMAND} -DWEB_DIR=${FOOTSCAN_VIEWER_WEB_DIR} -DPAGE_DIR=${FOOTSCAN_VIEWER_PAGE_DIR}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/bundle.cmake
  DEPENDS ${viewer_web_sources} ${FOOTSCAN_VIEWER_WEB_DIR}/index.html
          ${FOOTSCAN_VIEWER_WEB_DIR}/package-lock.json ${CMAKE_CURRENT_SOURCE_DIR}/bundle.cmake
  COMMENT "Bundling the viewer page (three.js, esbuild) into ${FOOTSCAN_VIEWER_PAGE_DIR}"
  VERBATIM)
add_custom_target(viewer_bundle ALL
  DEPENDS ${FOOTSCAN_VIEWER_PAGE_DIR}/app.js ${FOOTSCAN_VIEWER_PAGE_DIR}/index.html)
set(FOOTSCAN_VIEWER_INSTALL_DIR ${CMAKE_INSTALL_FULL_DATADIR}/footscan/viewer)
install(DIRECTORY ${FOOTSCAN_VIEWER_PAGE_DIR}/ DESTINATION ${CMAKE_INSTALL_DATADIR}/footscan/viewer)
target_compile_definitions(footscan_viewer PRIVATE
    FOOTSCAN_VIEWER_BUNDLE_DIR="${FOOTSCAN_VIEWER_PAGE_DIR}"
    FOOTSCAN_VIEWER_INSTALL_DIR="${FOOTSCAN_VIEWER_INSTALL_DIR}")
add_dependencies(footscan_viewer viewer_bundle)

# Browser end-to-end tests (label `browser`): node + playwright-core drive Debian's chromium
# headless against `footscan view` on a session the test makes (tests/browser/).
find_program(FOOTSCAN_NODE NAMES node nodejs)
set(FOOTSCAN_CHROMIUM /usr/bin/chromium CACHE FILEPATH "Chromium for the browser tests")
if(FOOTSCAN_NODE)
  set(browser_env "FOOTSCAN_PROGRESS=0;FOOTSCAN_BINARY_DIR=${PROJECT_BINARY_DIR};FOOTSCAN_SOURCE_DIR=${PROJECT_SOURCE_DIR};FOOTSCAN_WEB_DIR=${FOOTSCAN_VIEWER_WEB_DIR};FOOTSCAN_CHROMIUM=${FOOTSCAN_CHROMIUM}")
  # The session both pages show, made once by the footscan command (a CTest fixture).
  add_test(NAME viewer/browser_session
           COMMAND ${FOOTSCAN_NODE} ${PROJECT_SOURCE_DIR}/tests/browser/session_fixture.mjs)
  set_tests_properties(viewer/browser_session PROPERTIES
      LABELS "viewer;browser" TIMEOUT 600 FIXTURES_SETUP browser_session ENVIRONMENT "${browser_env}")
  foreach(name viewer report)
    add_test(NAME viewer/browser_${name}
             COMMAND ${FOOTSCAN_NODE} ${PROJECT_SOURCE_DIR}/tests/browser/${name}_page_test.mjs)
    set_tests_properties(viewer/browser_${name} PROPERTIES
        LABELS "viewer;browser" TIMEOUT 300 FIXTURES_REQUIRED browser_session
        ENVIRONMENT "${browser_env}")
  endforeach()
endif()
