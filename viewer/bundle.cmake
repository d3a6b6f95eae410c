# Bundles the viewer page (cmake -DWEB_DIR=viewer/web -DPAGE_DIR=<out> -P bundle.cmake): esbuild
# from viewer/web/node_modules makes app.js (three.js included, no network at run time) and
# index.html is copied beside it. Never downloads: missing packages are an error saying which
# command installs them.
set(esbuild ${WEB_DIR}/node_modules/.bin/esbuild)
if(NOT EXISTS ${esbuild} OR NOT EXISTS ${WEB_DIR}/node_modules/three/package.json)
  message(FATAL_ERROR "The viewer's npm packages are not installed (${WEB_DIR}/node_modules). "
                      "Install them once with:\n  npm ci --prefix ${WEB_DIR}\n"
                      "(tools/install-deps.sh runs it; the build never downloads anything).")
endif()
file(MAKE_DIRECTORY ${PAGE_DIR})
execute_process(
  COMMAND ${esbuild} ${WEB_DIR}/src/main.js --bundle --format=esm --target=es2020 --minify
          --sourcemap --legal-comments=linked --log-level=warning --outfile=${PAGE_DIR}/app.js
  RESULT_VARIABLE result)
if(NOT result EQUAL 0)
  message(FATAL_ERROR "esbuild failed (${result}) bundling ${WEB_DIR}/src/main.js")
endif()
configure_file(${WEB_DIR}/index.html ${PAGE_DIR}/index.html COPYONLY)
