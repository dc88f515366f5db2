// The Identification view's import: a CSV (t, q1..q6, tau1..tau6) or RTDE recording
// (timestamp, actual_q_*, target_moment_* or actual_current_* with torque constants) read in
// the browser and sent as text to POST /api/identification/import; a bad file's 422 (the
// row or column) is shown as the server words it, a good one's estimates as a table.
import { identificationImport } from "../api.js";
import { $, showFailure } from "../dom.js";
import { summary, table, whileBusy } from "./idnresult.js";

/** The recording's fields of the form; `constants` is "" or six comma-separated numbers,
 * sent as typed (numbers where they parse) so the server's 422 names what is wrong. */
async function recordingOf(form, file) {
  const rec = {
    content: await file.text(),
    name: file.name,
    format: form.querySelector("#idn-import-format").value,
    torque: form.querySelector("#idn-import-torque").value,
  };
  const raw = form.querySelector("#idn-import-constants").value.trim();
  if (raw !== "") rec.torque_constants = raw.split(/[,\s]+/).map((x) => (Number.isFinite(Number(x)) ? Number(x) : x));
  return rec;
}

export function initIdentificationImport() {
  const form = $("#idn-import-form");
  const out = $("#idn-import-result");
  form.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    const file = form.querySelector("#idn-import-file").files[0];
    if (!file) {
      showFailure(out, "Choose a recording file first.");
      out.dataset.state = "failed";
      return;
    }
    out.textContent = `Reading ${file.name} and identifying…`;
    await whileBusy(form, out, async () => {
      const body = { recording: await recordingOf(form, file), method: form.querySelector("#idn-import-method").value };
      const r = await identificationImport(body);
      out.textContent = "";
      out.append(summary(r), table(r, "idn-import-table"));
    });
  });
}
