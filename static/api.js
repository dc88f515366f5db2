// The REST API client: every call either resolves with JSON or throws an ApiError in words.

export class ApiError extends Error {
  /**
   * @param {string} message what went wrong, for a person
   * @param {number} status HTTP status (0: no answer)
   * @param {{path: string[], msg: string}[]} fields FastAPI validation errors, body-relative
   */
  constructor(message, status = 0, fields = []) {
    super(message);
    this.status = status;
    this.fields = fields;
  }
}

function describeLoc(loc) {
  const parts = (loc || []).filter((p) => p !== "body" && p !== "query" && p !== "path");
  return parts.map(String);
}

async function errorFrom(response, what) {
  let body = null;
  try {
    body = await response.json();
  } catch {
    body = null;
  }
  const detail = body && body.detail !== undefined ? body.detail : null;
  if (Array.isArray(detail)) {
    const fields = detail.map((d) => ({ path: describeLoc(d.loc), msg: d.msg || String(d) }));
    const lines = fields.map((f) => (f.path.length ? `${f.path.join(".")}: ${f.msg}` : f.msg));
    return new ApiError(`${what} was refused (${response.status}): ${lines.join("; ")}`, response.status, fields);
  }
  if (typeof detail === "string") {
    return new ApiError(`${what} failed (${response.status}): ${detail}`, response.status);
  }
  if (detail && typeof detail === "object") {
    return new ApiError(`${what} failed (${response.status}): ${JSON.stringify(detail)}`, response.status);
  }
  const text = response.statusText || "no explanation from the server";
  return new ApiError(`${what} failed (${response.status} ${text}).`, response.status);
}

const TOKEN_KEY = "ur5studio.apiToken";

/** The API token of this tab (set when the server asked for one), or null. */
export function apiToken() {
  try {
    return sessionStorage.getItem(TOKEN_KEY);
  } catch {
    return null;
  }
}

function rememberToken(token) {
  try {
    if (token) sessionStorage.setItem(TOKEN_KEY, token);
    else sessionStorage.removeItem(TOKEN_KEY);
  } catch {
    /* storage disabled: the token lasts for this request only */
  }
}

function askForToken(status) {
  const why =
    status === 403
      ? "The API token was not accepted. Enter the server's API token (UR5_API_TOKEN):"
      : "This server protects creating and deleting runs with an API token (UR5_API_TOKEN). Enter it:";
  const token = window.prompt(why, "");
  return token && token.trim() ? token.trim() : null;
}

async function send(method, url, body, label, token) {
  const headers = body === undefined ? {} : { "Content-Type": "application/json" };
  if (token) headers.Authorization = `Bearer ${token}`;
  try {
    return await fetch(url, {
      method,
      headers,
      body: body === undefined ? undefined : JSON.stringify(body),
    });
  } catch (err) {
    throw new ApiError(`${label}: the server did not answer (${err.message || "network error"}).`, 0);
  }
}

/**
 * JSON request to the API. When the server answers 401/403 (UR5_API_TOKEN is set), the user
 * is asked for the token once; it is kept for this tab (sessionStorage) and sent as a Bearer
 * token from then on.
 * @param {string} method
 * @param {string} url
 * @param {object|undefined} body
 * @param {string} what a short description for error messages ("Solving IK")
 */
export async function request(method, url, body, what) {
  const label = what || `${method} ${url}`;
  let token = apiToken();
  let response = await send(method, url, body, label, token);
  if ((response.status === 401 || response.status === 403) && method !== "GET") {
    const entered = askForToken(response.status);
    if (entered) {
      token = entered;
      response = await send(method, url, body, label, token);
      rememberToken(response.status === 401 || response.status === 403 ? null : token);
    }
  }
  if (!response.ok) throw await errorFrom(response, label);
  if (response.status === 204) return null;
  try {
    return await response.json();
  } catch {
    throw new ApiError(`${label}: the server's answer was not JSON.`, response.status);
  }
}

export const api = {
  get: (url, what) => request("GET", url, undefined, what),
  post: (url, body, what) => request("POST", url, body, what),
  del: (url, what) => request("DELETE", url, undefined, what),
};
