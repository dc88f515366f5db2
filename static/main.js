// UR5 Studio dashboard: wires the panels to the store (state.js) and starts them.
//
//   tabs.js             the four views (store.view)
//   panels/catalog.js   controllers and experiments → store.draft, or a launch
//   panels/form.js      store.draft → the launch form → POST /api/runs → store.shown
//   panels/live.js      store.shown → status, progress, plots (liveplot.js) → store.runInfo
//   panels/metrics.js   store.runInfo → metrics, ILC bound and iterations
//   panels/analysis.js  the form's loop → POST /api/analysis(/map) → poles, Bode, map
//   panels/history.js   the run history and the overlay → store.shown
//   panels/identification.js  POST /api/identification → the estimates' table
//   panels/kinematics.js, panels/scene.js, panels/status.js
//   panels/studies.js   the Studies tab: build, launch, follow (studyresults.js) → store.shown
// api.js is the only module that knows the API's request and response shapes.
import { runRequestSchema } from "./api.js";
import { notify } from "./notices.js";
import { initAnalysis } from "./panels/analysis.js";
import { loadCatalog } from "./panels/catalog.js";
import { initEnvironment } from "./panels/environment.js";
import { initForm } from "./panels/form.js";
import { initHistory } from "./panels/history.js";
import { initIdentification } from "./panels/identification.js";
import { initKinematics } from "./panels/kinematics.js";
import { initLive } from "./panels/live.js";
import { initMetrics } from "./panels/metrics.js";
import { initScene, loadSceneInfo } from "./panels/scene.js";
import { initStudies } from "./panels/studies.js";
import { checkHealth } from "./panels/status.js";
import { store } from "./state.js";
import { initTabs, showView } from "./tabs.js";

async function main() {
  // Tabs first: a view is on screen before the panels that draw into it hear of it.
  initTabs();
  initEnvironment();
  initForm();
  initLive();
  initMetrics();
  initAnalysis();
  initHistory();
  initKinematics();
  initIdentification();
  initScene();
  initStudies();
  checkHealth();
  try {
    store.set({ runRequest: await runRequestSchema() });
  } catch (err) {
    // The form still has the controller's parameters; the server's defaults do the rest.
    notify(`${err.message} The simulation and plant fields are not shown.`, "error");
  }
  await Promise.all([loadCatalog(), loadSceneInfo()]);
  showView(location.hash.slice(1));
  document.body.dataset.ready = "true";
}

window.addEventListener("DOMContentLoaded", () => {
  main().catch((err) => notify(`The dashboard could not start: ${err.message}`));
});
