// The case's teaching text (Markdown from the case folder) rendered as HTML: headings,
// paragraphs, lists, **bold** and *italic*. Everything is escaped first, so a case cannot
// inject markup into the page.

export function escapeHtml(s: string): string {
  return s.replace(/[&<>"']/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;" })[c]!);
}

function inline(s: string): string {
  return escapeHtml(s)
    .replace(/\*\*(.+?)\*\*/g, "<strong>$1</strong>")
    .replace(/\*(.+?)\*/g, "<em>$1</em>")
    .replace(/`(.+?)`/g, "<code>$1</code>");
}

export function renderMarkdown(md: string): string {
  const out: string[] = [];
  let para: string[] = [];
  let list: string[] | null = null;
  let ordered = false;
  const flush = () => {
    if (para.length) out.push(`<p>${inline(para.join(" "))}</p>`);
    para = [];
    if (list) out.push(`<${ordered ? "ol" : "ul"}>${list.map((li) => `<li>${inline(li)}</li>`).join("")}</${ordered ? "ol" : "ul"}>`);
    list = null;
  };
  for (const raw of md.split(/\r?\n/)) {
    const line = raw.trimEnd();
    const h = /^(#{1,4})\s+(.*)$/.exec(line);
    const ul = /^\s*[-*]\s+(.*)$/.exec(line);
    const ol = /^\s*\d+[.)]\s+(.*)$/.exec(line);
    if (h) {
      flush();
      const level = Math.min(4, h[1].length + 2);
      out.push(`<h${level}>${inline(h[2])}</h${level}>`);
    } else if (ul || ol) {
      if (para.length) {
        out.push(`<p>${inline(para.join(" "))}</p>`);
        para = [];
      }
      const isOl = !!ol;
      if (list && ordered !== isOl) flush();
      ordered = isOl;
      list = list ?? [];
      list.push((ul ?? ol)![1]);
    } else if (!line.trim()) {
      flush();
    } else if (list && /^\s{2,}/.test(raw)) {
      list[list.length - 1] += " " + line.trim();
    } else {
      if (list) flush();
      para.push(line.trim());
    }
  }
  flush();
  return out.join("\n");
}

const ENTITIES: Record<string, string> = { "&amp;": "&", "&lt;": "<", "&gt;": ">", "&quot;": '"', "&#39;": "'" };
const TAGS = /<(\/?)(p|ul|ol|li|h[1-6]|strong|em|code)>|([^<]+)/g;

/** renderMarkdown's result as DOM nodes, built without the HTML parser: every "<" in it is
 *  one of the few tags renderMarkdown writes (the text itself was escaped), and the text
 *  between them is unescaped into text nodes. */
export function markdownNodes(md: string): DocumentFragment {
  const root = document.createDocumentFragment();
  const open: Node[] = [root];
  const names: string[] = [""];
  for (const m of renderMarkdown(md).matchAll(TAGS)) {
    const top = open[open.length - 1];
    if (m[3] !== undefined) {
      top.appendChild(document.createTextNode(m[3].replace(/&(amp|lt|gt|quot|#39);/g, (e) => ENTITIES[e])));
    } else if (!m[1]) {
      const el = document.createElement(m[2]);
      top.appendChild(el);
      open.push(el);
      names.push(m[2]);
    } else {
      // a closing tag closes up to its opening one; emphasis closed with it is opened again
      // after it, as the HTML parser does (** and * may overlap: "**a *b** c*")
      const i = names.lastIndexOf(m[2]);
      if (i > 0) {
        const reopen = names.slice(i + 1);
        open.length = i;
        names.length = i;
        for (const tag of reopen) {
          const el = document.createElement(tag);
          open[open.length - 1].appendChild(el);
          open.push(el);
          names.push(tag);
        }
      }
    }
  }
  return root;
}
