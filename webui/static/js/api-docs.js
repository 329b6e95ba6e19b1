// The API reference page: Swagger UI or ReDoc over /openapi.json, from the vendored bundles
// (classic scripts the template runs before this module, whose globals these are). Set up here
// rather than inline, so the page works under `script-src 'self'`.
import { hook } from "./hooks.js";

function start(node) {
  const url = node.dataset.specUrl;
  const loaded = () => {
    node.dataset.loaded = "true";
  };
  if (node.dataset.viewer === "swagger") {
    const { SwaggerUIBundle } = window;
    hook.docs = SwaggerUIBundle({
      url,
      domNode: node,
      deepLinking: true,
      validatorUrl: null, // never send the spec to swagger.io's validator
      presets: [SwaggerUIBundle.presets.apis],
      layout: "BaseLayout",
      onComplete: loaded,
      // "Try it out" from this page: a write authenticated by the login cookie must say it comes
      // from the dashboard (server/api/deps.py, request_token), as the dashboard's own calls do.
      requestInterceptor: (request) => {
        request.headers["X-Requested-With"] = "impb";
        return request;
      },
    });
  } else {
    window.Redoc.init(url, { hideDownloadButton: false, disableSearch: false }, node, loaded);
  }
}

const node = document.getElementById("api-docs");
if (node) start(node);
