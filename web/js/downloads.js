// The download links of a job's artefacts, the same in every view: a click fetches the file
// with the bearer token and saves it under the name the API's `Content-Disposition` gives; the
// `href` stays the artefact's path, so the link can be copied and works as it is where no token
// is needed.

import * as api from "./api.js";
import { download, h, status } from "./dom.js";

/**
 * A `<ul id={id}>` of links to `files`, each `[path, label, file, binary]`: saved as
 * `${prefix}-${file}` unless the API names it; `binary` (a map's FMU) reads the bytes, never
 * text. A failed download is reported on `statusLine`.
 */
export function downloadList(id, prefix, files, statusLine) {
  const link = ([path, label, file, binary = false]) => {
    const name = `${prefix}-${file}`;
    const save = (ev) => {
      ev.preventDefault();
      const fetched = binary
        ? api.artefactBlob(path, name).then((f) => download(f.blob, f.filename, f.type))
        : api.artefactFile(path, name).then((f) => download(f.text, f.filename, f.type));
      fetched.catch((e) => status(statusLine, "error", `Could not download ${label}: ${e.message}`));
    };
    return h("li", {}, h("a", { href: path, download: name, onclick: save, "data-file": file }, label));
  };
  return h("ul", { class: "downloads", id, "aria-label": "Downloads" }, files.map(link));
}
