// The API reference page: Swagger UI or ReDoc over /openapi.json, from the vendored bundles.
// Set up here rather than inline, so the page works under `script-src 'self'`.
"use strict";

(function () {
  const node = document.getElementById("api-docs");
  if (!node) return;
  const url = node.dataset.specUrl;
  if (node.dataset.viewer === "swagger") {
    window.impbDocs = window.SwaggerUIBundle({
      url,
      domNode: node,
      deepLinking: true,
      validatorUrl: null, // never send the spec to swagger.io's validator
      presets: [window.SwaggerUIBundle.presets.apis],
      layout: "BaseLayout",
      onComplete: () => { node.dataset.loaded = "true"; },
    });
  } else {
    window.Redoc.init(url, { hideDownloadButton: false, disableSearch: false }, node, () => { node.dataset.loaded = "true"; });
  }
})();
