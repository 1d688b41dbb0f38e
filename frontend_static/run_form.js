// The run form, built from the service's OpenAPI schema (RunConfigIn): every field with its
// default, unit and bounds as the API states them. Values are sent as typed, so a bad value is
// judged (and explained) by the API, not silently fixed by the browser.

import { api, el } from "./api.js";

const SECTIONS = [
  ["", "Run"],
  ["beams", "Beams"],
  ["field", "Field: rows of beams (count 0 and no rows: the beams above, one row)"],
  ["oscillation", "Oscillation"],
  ["sensing", "Sensing"],
  ["control", "Control"],
];
const ADVANCED = ["contact", "record_hz"]; // folded away under "Advanced"

function resolve(schema, components) {
  if (schema && schema.$ref) return components[schema.$ref.split("/").pop()];
  if (schema && schema.allOf && schema.allOf.length === 1) return resolve(schema.allOf[0], components);
  return schema;
}

// [{path, schema}] for every leaf of RunConfigIn, in schema order.
function leaves(schema, components, prefix = "") {
  const out = [];
  for (const [name, prop] of Object.entries(schema.properties || {})) {
    const sub = resolve(prop, components);
    if (sub && sub.type === "object" && sub.properties) out.push(...leaves(sub, components, `${prefix}${name}.`));
    else out.push({ path: prefix + name, schema: sub || prop });
  }
  return out;
}

function fmt(v) {
  return Number.isInteger(v) ? String(v) : String(+v.toPrecision(6));
}

function boundsText(s) {
  const unit = (s.description || "").replace(/^in \[[^\]]*\]\s*/, "").replace(/^one of .*/, "");
  if (s.minimum !== undefined && s.maximum !== undefined) {
    return `[${fmt(s.minimum)}, ${fmt(s.maximum)}]${unit ? " " + unit : ""}`;
  }
  return unit;
}

function makeInput(path, s) {
  const id = `f-${path.replaceAll(".", "-")}`;
  if (s.enum) {
    const input = el("select", { id, name: path });
    for (const v of s.enum) input.append(el("option", { value: v, textContent: v }));
    input.value = s.default;
    return input;
  }
  if (s.type === "boolean") return el("input", { id, name: path, type: "checkbox", checked: !!s.default });
  return el("input", {
    id,
    name: path,
    type: "text",
    inputMode: s.type === "integer" ? "numeric" : "decimal",
    value: s.default === undefined ? "" : String(s.default),
    size: s.type === "array" ? 30 : 10,
    placeholder: s.type === "array" ? "JSON list" : "",
  });
}

export class RunForm {
  constructor(container) {
    this.container = container;
    this.fields = new Map(); // path -> {schema, input, wrap, error}
  }

  async load() {
    const spec = await api("/openapi.json");
    const components = spec.components.schemas;
    const root = components.RunConfigIn;
    const all = leaves(root, components);
    const groups = new Map(SECTIONS.map(([key, title]) => [key, { title, items: [] }]));
    const advanced = [];
    for (const leaf of all) {
      const section = leaf.path.includes(".") ? leaf.path.split(".")[0] : "";
      if (ADVANCED.includes(section) || ADVANCED.includes(leaf.path)) advanced.push(leaf);
      else (groups.get(section) || groups.get("")).items.push(leaf);
    }
    this.container.replaceChildren();
    for (const { title, items } of groups.values()) {
      if (items.length) this.container.append(this.group(title, items));
    }
    if (advanced.length) {
      const details = el("details", {}, el("summary", { textContent: "Advanced (contact model, recording)" }));
      details.append(this.group("Advanced", advanced));
      this.container.append(details);
    }
  }

  group(title, items) {
    const box = el("fieldset", {}, el("legend", { textContent: title }));
    const grid = el("div", { class: "group" });
    for (const { path, schema } of items) {
      const input = makeInput(path, schema);
      const error = el("span", { class: "field-error" });
      const label = path.includes(".") ? path.split(".").slice(1).join(".") : path;
      const wrap = el(
        "label",
        { class: "field", htmlFor: input.id, dataset: { path } },
        el("span", { class: "name", textContent: label }),
        input,
        el("span", { class: "bounds", textContent: boundsText(schema) }),
        error,
      );
      this.fields.set(path, { schema, input, wrap, error });
      grid.append(wrap);
    }
    box.append(grid);
    return box;
  }

  // The config as nested JSON; empty inputs are left out (the service's default applies).
  values() {
    const config = {};
    for (const [path, { schema, input }] of this.fields) {
      let value;
      if (schema.type === "boolean") value = input.checked;
      else if (schema.enum) value = input.value;
      else if (schema.type === "array") {
        // A list is typed as JSON (field.rows: [{"k1": 0.01, "k2": 0.01}, ...]); text that is
        // not JSON is sent as it is, for the API to explain.
        const raw = input.value.trim();
        if (raw === "") continue;
        try {
          value = JSON.parse(raw);
        } catch {
          value = raw;
        }
      } else {
        const raw = input.value.trim();
        if (raw === "") continue;
        const num = Number(raw);
        value = Number.isFinite(num) && /^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$/.test(raw) ? num : raw;
      }
      const parts = path.split(".");
      let node = config;
      for (const p of parts.slice(0, -1)) node = node[p] ??= {};
      node[parts.at(-1)] = value;
    }
    return config;
  }

  reset() {
    for (const [, { schema, input }] of this.fields) {
      if (schema.type === "boolean") input.checked = !!schema.default;
      else input.value = schema.default === undefined ? "" : String(schema.default);
    }
    this.clearErrors();
  }

  clearErrors() {
    for (const [, f] of this.fields) {
      f.wrap.classList.remove("invalid");
      f.error.textContent = "";
    }
  }

  // Mark the fields named by an ApiError's items (paths may carry a prefix such as "base.").
  showErrors(items) {
    this.clearErrors();
    for (const item of items) {
      if (!item.field) continue;
      const path = [...this.fields.keys()].find((p) => item.field === p || item.field.endsWith("." + p));
      const f = path && this.fields.get(path);
      if (f) {
        f.wrap.classList.add("invalid");
        f.error.textContent = item.message;
      }
    }
  }

  strategies() {
    const f = this.fields.get("strategy");
    return f && f.schema.enum ? f.schema.enum : [];
  }
}
