# bash completion for hydroctl. The candidates come from hydroctl itself
# (`hydroctl __complete WORD...`, made from its command tables), so this file
# never needs to change when a command or option is added.
_hydroctl() {
  local cur=${COMP_WORDS[COMP_CWORD]} IFS=$'\n'
  local -a words=("${COMP_WORDS[@]:1:COMP_CWORD-1}")
  local candidates
  candidates=$("${COMP_WORDS[0]}" __complete "${words[@]}" 2>/dev/null) || return
  if [[ -z $candidates ]]; then
    # An option's value (a file, a time) or nothing to offer: file names.
    compopt -o default 2>/dev/null
    COMPREPLY=()
    return
  fi
  COMPREPLY=($(compgen -W "$candidates" -- "$cur"))
}
complete -F _hydroctl hydroctl
