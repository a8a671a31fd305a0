import { defineConfig } from "vite";

// `npm run build` writes dist/, which the Python server (husp serve) serves.
// `npx vite` serves the sources with /api and /ws proxied to a running `husp serve`.
export default defineConfig({
  build: {
    outDir: "dist",
    emptyOutDir: true,
    chunkSizeWarningLimit: 900,
    // two pages: the trainee's app and the authoring studio (husp author)
    rollupOptions: { input: { main: "index.html", author: "author.html" } },
  },
  server: {
    proxy: {
      "/api": "http://127.0.0.1:8770",
      "/ws": { target: "ws://127.0.0.1:8770", ws: true },
    },
  },
});
