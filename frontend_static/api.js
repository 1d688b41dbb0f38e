// The service's REST API (docs/api.md) and how its errors are shown.
//
// Errors come back as 4xx JSON: {"detail": [{"field": "beams.k1", "message": "must be <= 5.0 ..."}]}
// (a plain string detail is accepted too). ApiError keeps them as {field, message} items.

const TOKEN_KEY = "beamsense.api_token";

export class ApiError extends Error {
  constructor(status, items) {
    super(items.map((i) => (i.field ? `${i.field}: ${i.message}` : i.message)).join("; "));
    this.status = status;
    this.items = items;
  }
}

export function getToken() {
  return localStorage.getItem(TOKEN_KEY) || "";
}

export function setToken(value) {
  if (value) localStorage.setItem(TOKEN_KEY, value);
  else localStorage.removeItem(TOKEN_KEY);
}

function errorItems(status, statusText, data) {
  const detail = data && data.detail;
  if (Array.isArray(detail) && detail.length) {
    return detail.map((d) =>
      typeof d === "string"
        ? { field: null, message: d }
        : {
            field: d.field ?? (Array.isArray(d.loc) ? d.loc.filter((p) => p !== "body").join(".") : null),
            message: d.message ?? d.msg ?? JSON.stringify(d),
          },
    );
  }
  if (typeof detail === "string") return [{ field: null, message: detail }];
  return [{ field: null, message: `HTTP ${status} ${statusText}`.trim() }];
}

export async function api(path, { method = "GET", body } = {}) {
  const headers = { Accept: "application/json" };
  if (body !== undefined) headers["Content-Type"] = "application/json";
  const token = getToken();
  if (token && method !== "GET") headers.Authorization = `Bearer ${token}`;
  let res;
  try {
    res = await fetch(path, {
      method,
      headers,
      body: body === undefined ? undefined : JSON.stringify(body),
    });
  } catch (err) {
    throw new ApiError(0, [{ field: null, message: `cannot reach the service: ${err.message}` }]);
  }
  const text = await res.text();
  let data = null;
  try {
    data = text ? JSON.parse(text) : null;
  } catch {
    data = null;
  }
  if (!res.ok) throw new ApiError(res.status, errorItems(res.status, res.statusText, data));
  return data;
}

// Show a message box: kind "ok" | "error" | "" (clear). ``content`` is text or an ApiError.
export function showMessage(el, kind, content, title) {
  el.className = `message ${kind}`.trim();
  el.replaceChildren();
  if (!kind) return;
  if (content instanceof ApiError) {
    const head = document.createElement("strong");
    head.textContent = title || `The service rejected the request (HTTP ${content.status}):`;
    const list = document.createElement("ul");
    for (const item of content.items) {
      const li = document.createElement("li");
      if (item.field) {
        const code = document.createElement("code");
        code.textContent = item.field;
        li.append(code, `: ${item.message}`);
      } else {
        li.textContent = item.message;
      }
      list.append(li);
    }
    el.append(head, list);
  } else if (content instanceof Node) {
    el.append(content);
  } else {
    el.textContent = String(content);
  }
}

export function el(tag, props = {}, ...children) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(props)) {
    if (k === "class") node.className = v;
    else if (k === "dataset") Object.assign(node.dataset, v);
    else if (k in node) node[k] = v;
    else node.setAttribute(k, v);
  }
  node.append(...children.filter((c) => c !== null && c !== undefined));
  return node;
}
