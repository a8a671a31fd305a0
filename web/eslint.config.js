// ESLint for the web app's TypeScript (make lint runs it, next to tsc and Prettier).
import js from "@eslint/js";
import tseslint from "typescript-eslint";

export default tseslint.config(
  // tests/ and scripts/ run under node (and in the page): Prettier checks their form
  { ignores: ["dist/", "node_modules/", "test-artifacts/", "tests/", "scripts/"] },
  js.configs.recommended,
  ...tseslint.configs.recommended,
  {
    files: ["src/**/*.ts"],
    rules: {
      "@typescript-eslint/no-explicit-any": "error",
    },
  },
);
